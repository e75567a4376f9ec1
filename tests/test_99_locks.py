"""One writer per output: a second command writing the same --out is refused at once, in one line,
before any work; a killed writer leaves no stale lock."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from pyroswarm import outputs as io
from pyroswarm.cli import main
from pyroswarm.errors import InputError

HOLD = """
import sys, time
from pathlib import Path
from pyroswarm.outputs import check_output_folder, check_output_file
(check_output_file if sys.argv[2] == "file" else check_output_folder)(Path(sys.argv[1]))
print("locked", flush=True)
time.sleep(60)
"""


def holder(path, kind="folder", env=None):
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(path), kind], stdout=subprocess.PIPE, text=True, env=env)
    assert p.stdout.readline().strip() == "locked"
    return p


SIM = ["simulate", "--instance", "Sub20x20", "--hours", "1", "--ignition", "95"]


def test_a_second_writer_is_refused_and_the_first_keeps_its_folder(tmp_path, capsys):
    out = tmp_path / "results"
    assert main(SIM + ["--out", str(out)]) == 0  # an earlier result of pyroswarm's own
    before = sorted(x.name for x in out.iterdir())
    capsys.readouterr()
    p = holder(out)
    try:
        code = main(["run", "--scenario", "forest20-c", "--planner", "greedy", "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and f"another pyroswarm process (pid {p.pid}) is writing it" in err, err
        assert len(err.strip().splitlines()) == 1
        assert sorted(x.name for x in out.iterdir()) == before
        # a different folder is not locked
        code = main(
            ["simulate", "--instance", "Sub20x20", "--hours", "1", "--ignition", "95", "--out", str(tmp_path / "other")]
        )
        assert code == 0, capsys.readouterr().err
    finally:
        p.kill()
        p.wait()
    # the holder was killed: its lock went with it
    assert main(["simulate", "--instance", "Sub20x20", "--hours", "1", "--ignition", "95", "--out", str(out)]) == 0


def test_file_outputs_are_locked_too(tmp_path, capsys):
    target = tmp_path / "d.npz"
    p = holder(target, "file")
    try:
        code = main(["dataset", "--environments", "1", "--fires", "1", "--out", str(target)])
        err = capsys.readouterr().err
        assert code == 2 and "is writing it" in err and not target.exists(), err
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait()


def test_the_lock_is_released_on_exit_and_leaves_nothing_behind(tmp_path):
    out = tmp_path / "o"
    io.lock_output(out)
    (fd, lock), *_ = io._LOCKS[str(out.resolve())]
    assert lock.exists() and lock.read_text() == str(os.getpid())
    io.lock_output(out)  # the holder may take its own lock again
    io.release_outputs()
    assert not lock.exists() and not io._LOCKS
    t0 = time.perf_counter()
    io.lock_output(out)  # and it is free again at once
    io.release_outputs()
    assert time.perf_counter() - t0 < 1.0
    assert list(tmp_path.iterdir()) == []  # nothing was written next to the output


@pytest.mark.parametrize(
    ("held", "wanted"),
    [("o", "o/sub"), ("o/sub", "o"), ("o/a/b", "o")],
    ids=["inside-a-held-folder", "holding-a-held-folder", "holding-a-deeper-one"],
)
def test_nested_outputs_are_refused_while_either_is_written(held, wanted, tmp_path, capsys):
    p = holder(tmp_path / held)
    try:
        code = main(SIM + ["--out", str(tmp_path / wanted)])
        err = capsys.readouterr().err
        assert code == 2 and "another pyroswarm process" in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / wanted).exists() or not any((tmp_path / wanted).iterdir())
    finally:
        p.kill()
        p.wait()
    assert main(SIM + ["--out", str(tmp_path / wanted)]) == 0  # free once the holder is gone


def test_the_lock_does_not_depend_on_tmpdir(tmp_path, capsys):
    """Two shells with different TMPDIRs still see each other's locks."""
    other = tmp_path / "elsewhere"
    other.mkdir()
    p = holder(tmp_path / "o", env={**os.environ, "TMPDIR": str(other)})
    try:
        code = main(SIM + ["--out", str(tmp_path / "o")])
        assert code == 2 and "is writing it" in capsys.readouterr().err
    finally:
        p.kill()
        p.wait()


def test_a_library_write_holds_its_lock_only_while_it_writes(tmp_path):
    """write_run outside the CLI: the folder is locked while it is written, and free after."""
    from pyroswarm.mission.episode import run_episode
    from pyroswarm.report.episode import write_run

    ep = run_episode("forest20-c", "greedy", 0)
    out = tmp_path / "run"
    write_run(out, ep)
    assert (out / "summary.json").exists() and str(out.resolve()) not in io._LOCKS
    p = holder(out)  # another process can take it now
    try:
        with pytest.raises(InputError, match="is writing it"):
            write_run(out, ep)
    finally:
        p.kill()
        p.wait()
