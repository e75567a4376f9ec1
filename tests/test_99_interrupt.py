"""Ctrl-C stops a command at once, whatever it is doing: in Python, in HiGHS, or inside a SCIP solve
(which catches SIGINT itself and used to lose it)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest


@pytest.mark.parametrize("after", [3.0, 9.0])  # in the drone-pattern phase; in SCIP's solves
def test_ctrl_c_during_planning_exits_130_at_once(after):
    cmd = [sys.executable, "-m", "pyroswarm", "plan", "--scenario", "patchy100-eight-fires", "--planner", "mip-ccro",
           "--time-limit", "12"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(after)
    assert p.poll() is None, "the plan ended before the interrupt: the test needs a longer solve"
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 130, (out, err)
    assert time.perf_counter() - sent < 3.0
    assert err.strip().splitlines()[-1] == "pyroswarm: interrupted" and "Traceback" not in err
    assert out == ""  # no plan printed
