"""Ctrl-C stops a command at once, whatever it is doing: in Python, in HiGHS, or inside a SCIP solve
(which catches SIGINT itself and used to lose it)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest


def spawn(cmd):
    """The command in a child that takes Ctrl-C as a terminal would (background jobs ignore SIGINT)."""
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def interrupt_after(cmd, after: float):
    """Start cmd, Ctrl-C it `after` seconds in; (exit code, seconds it took to stop, stdout, stderr)."""
    p = spawn(cmd)
    time.sleep(after)
    assert p.poll() is None, "the command ended before the interrupt: the test needs a longer one"
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    return p.returncode, time.perf_counter() - sent, out, err


@pytest.mark.slow
@pytest.mark.parametrize("after", [3.0, 9.0])  # in the drone-pattern phase; in SCIP's solves
def test_ctrl_c_during_planning_exits_130_at_once(after):
    cmd = [
        sys.executable,
        "-m",
        "pyroswarm",
        "plan",
        "--scenario",
        "patchy100-eight-fires",
        "--planner",
        "mip-ccro",
        "--time-limit",
        "12",
    ]
    code, took, out, err = interrupt_after(cmd, after)
    assert code == 130, (out, err)
    assert took < 3.0
    assert err.strip().splitlines()[-1] == "pyroswarm: interrupted" and "Traceback" not in err
    assert out == ""  # no plan printed


@pytest.mark.slow
@pytest.mark.parametrize("after", [0.5, 2.0, 6.0])  # loading; the first slots; a 300-cell slot's solve
def test_ctrl_c_during_a_run_exits_130_within_2_s_and_keeps_the_old_output(after, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("earlier result")
    from pyroswarm.outputs import MANIFEST, write_manifest

    write_manifest(out)  # an earlier result of pyroswarm's own
    cmd = [
        sys.executable,
        "-m",
        "pyroswarm",
        "run",
        "--scenario",
        "patchy100-eight-fires",
        "--planner",
        "mip-ccro",
        "--time-limit",
        "5",
        "--out",
        str(out),
    ]
    code, took, _, err = interrupt_after(cmd, after)
    assert code == 130 and took < 2.0, err
    assert err.strip().splitlines()[-1] == "pyroswarm: interrupted" and "Traceback" not in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["run"]  # no staging folder left
    assert sorted(x.name for x in out.iterdir()) == [MANIFEST, "keep.txt"]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_bench_stops_on_a_signal_and_leaves_no_worker(sig, tmp_path):
    """bench on 2 worker processes: the signal to the parent alone ends it (exit 130) within 2 s,
    its workers are gone (they die at once on the parent's SIGTERM, even inside a SCIP solve), and
    the output folder was never written."""
    out = tmp_path / "bench"
    cmd = [
        sys.executable,
        "-m",
        "pyroswarm",
        "bench",
        "--scenarios",
        "forest20-a",
        "--planners",
        "mip-ccro",
        "--seeds",
        "40",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    p = spawn(cmd)
    deadline = time.time() + 30
    workers: list[str] = []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.5)
        workers = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    assert len(workers) >= 2, "no worker processes seen"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(sig)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130 and time.perf_counter() - sent < 2.0, err
    assert err.strip().splitlines()[-1] == "pyroswarm: interrupted" and "Traceback" not in err
    time.sleep(0.5)
    alive = [w for w in workers if subprocess.run(["kill", "-0", w], capture_output=True).returncode == 0]
    assert alive == []
    assert not out.exists()


def test_an_import_broken_by_ctrl_c_counts_as_the_interrupt():
    """Ctrl-C while an extension module initializes raises ImportError from the KeyboardInterrupt;
    the command treats it as the interrupt (exit 130), any other ImportError as an error."""
    from pyroswarm.process import caused_by_interrupt as _caused_by_interrupt

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise ImportError("initialization failed") from ki
    except ImportError as exc:
        assert _caused_by_interrupt(exc)
    assert not _caused_by_interrupt(ImportError("no module named x"))


def test_a_scip_solve_in_a_thread_leaves_ctrl_c_to_the_main_thread(capfd):
    """SCIP's own SIGINT handler is the process's while it solves: a solve in a thread (the pattern
    phase's integer program) took Ctrl-C from the main thread and printed on stdout. With
    plan.scip.optimize it is the main thread's KeyboardInterrupt, and stdout stays empty."""
    import os
    import threading

    import numpy as np
    import pyscipopt

    from pyroswarm.plan.scip import interrupt_solve, optimize

    rng = np.random.default_rng(3)  # a market-split program: hard for its size, so it is still solving
    a = rng.integers(0, 100, size=(4, 40))
    m = pyscipopt.Model()
    m.hideOutput()
    m.setParam("limits/time", 20.0)
    x = [m.addVar(vtype="B") for _ in range(40)]
    for row in a:
        m.addCons(pyscipopt.quicksum(int(c) * v for c, v in zip(row, x, strict=True)) == int(row.sum()) // 2)
    stopped = []

    def solve() -> None:
        try:
            optimize(m)
        except KeyboardInterrupt:  # what optimize raises for a solve stopped by interruptSolve
            stopped.append(True)

    t = threading.Thread(target=solve, daemon=True)
    t.start()
    time.sleep(0.5)
    assert t.is_alive()
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5.0)
    interrupt_solve(m, t.is_alive)
    t.join(timeout=10)
    assert not t.is_alive() and stopped
    assert "CTRL" not in capfd.readouterr().out
