"""pyroswarm never deletes what it did not write: `--out` at a folder of someone else's files, the
working folder, an input or anything holding one is refused before any work, in one line, exit 2,
with every file where it was. File outputs refuse special files and inputs. Stale staging from a
killed run is cleared by the next writer."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

from pyroswarm import outputs
from pyroswarm.cli import main
from pyroswarm.config import bundled_scenarios
from pyroswarm.outputs import MANIFEST

SIM = ["simulate", "--instance", "Sub20x20", "--hours", "1", "--ignition", "95"]
RUN = ["run", "--scenario", "forest20-c", "--planner", "greedy"]
BENCH = ["bench", "--scenarios", "forest20-c", "--planners", "none", "--seeds", "1", "--workers", "1"]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (hidden ones too) and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def refused(capsys, argv, fragment) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err and fragment in lines[0], err
    return lines[0]


@pytest.fixture
def user_folder(tmp_path):
    """A folder of someone's files: a project with its .git, notes, a sub-folder."""
    f = tmp_path / "mine"
    (f / ".git" / "objects").mkdir(parents=True)
    (f / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (f / "notes.txt").write_text("three years of field notes")
    (f / "data").mkdir()
    (f / "data" / "plot.csv").write_text("x,y\n1,2\n")
    return f


@pytest.mark.parametrize("command", [SIM, RUN, BENCH, ["demo"]], ids=["simulate", "run", "bench", "demo"])
def test_a_folder_of_other_files_is_refused_and_kept(command, user_folder, capsys, monkeypatch):
    monkeypatch.chdir(user_folder.parent)
    before = snapshot(user_folder)
    refused(capsys, command + ["--out", str(user_folder)], "holds files pyroswarm did not write")
    assert snapshot(user_folder) == before
    assert sorted(p.name for p in user_folder.parent.iterdir()) == ["mine"]  # no staging beside it


@pytest.mark.parametrize("victim", [".git/HEAD", "notes.txt", "data/plot.csv"])
def test_one_foreign_file_anywhere_in_an_old_result_is_enough_to_refuse(victim, user_folder, tmp_path, capsys):
    out = tmp_path / "res"
    assert main(SIM + ["--out", str(out)]) == 0
    capsys.readouterr()
    extra = out / victim
    extra.parent.mkdir(parents=True, exist_ok=True)
    extra.write_text("added by hand")
    before = snapshot(out)
    line = refused(capsys, SIM + ["--out", str(out)], "holds files pyroswarm did not write")
    assert victim in line
    assert snapshot(out) == before


def test_a_folder_pyroswarm_wrote_is_replaced_whole(tmp_path, capsys):
    out = tmp_path / "res"
    runs = tmp_path / "runs.csv"
    runs.write_text("ignition,weather\n95,Weather.csv\n96,Weather.csv\n97,Weather.csv\n")
    assert (
        main(["simulate", "--instance", "Sub20x20", "--hours", "2", "--runs", str(runs), "--gif", "--out", str(out)])
        == 0
    )
    assert (out / "Animations" / "Animation3.gif").exists()
    assert main(SIM + ["--out", str(out)]) == 0  # one run, no GIFs: nothing of the three runs may remain
    names = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert names == [MANIFEST, "Grids/Grids1/ForestGrid00.csv", "Grids/Grids1/ForestGrid01.csv", "simulate.json"]
    assert outputs.foreign_files(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "runs.csv"]


def test_an_empty_folder_may_be_written(tmp_path, capsys):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(SIM + ["--out", str(out)]) == 0
    assert (out / "simulate.json").exists()


def _bad_manifests():
    yield "not json", "{ this is not JSON"
    yield "another kind", '{"kind": "something else", "files": ["a.txt"]}'
    yield "files not a list", '{"kind": "pyroswarm output", "files": "a.txt"}'


@pytest.mark.parametrize("text", [t for _, t in _bad_manifests()], ids=[i for i, _ in _bad_manifests()])
def test_a_manifest_that_is_not_pyroswarms_protects_nothing(text, tmp_path, capsys):
    out = tmp_path / "res"
    out.mkdir()
    (out / "a.txt").write_text("keep")
    (out / MANIFEST).write_text(text)
    before = snapshot(out)
    refused(capsys, SIM + ["--out", str(out)], "holds files pyroswarm did not write")
    assert snapshot(out) == before


# -- outputs that are, hold or lie inside an input or the working folder ---------------------------
def _copy_instance(tmp_path) -> Path:
    from pyroswarm.fire.landscape import bundled_instance_dir

    dst = tmp_path / "forest"
    shutil.copytree(bundled_instance_dir("Sub20x20"), dst)
    return dst


def _scenario_on(tmp_path, instance: Path) -> Path:
    text = bundled_scenarios()["forest20-c"].read_text()
    lines = [f'instance = "{instance}"' if line.startswith("instance") else line for line in text.splitlines()]
    p = tmp_path / "scen" / "mine.toml"
    p.parent.mkdir(exist_ok=True)
    p.write_text("\n".join(lines) + "\n")
    return p


OVERLAPS = [
    # (id, --out relative to the case's folders, fragment)
    ("the-instance", lambda c: c["instance"], "is an input of this command"),
    ("inside-the-instance", lambda c: c["instance"] / "Weathers", "lies inside"),
    ("new-inside-the-instance", lambda c: c["instance"] / "new", "lies inside"),
    ("holding-the-instance", lambda c: c["root"], "holds"),
    ("holding-the-scenario", lambda c: c["scenario"].parent, "holds"),
    ("the-scenario-file", lambda c: c["scenario"], "exists and is not a folder"),
    ("the-working-folder", lambda c: Path("."), "is the working folder"),
    ("above-the-working-folder", lambda c: Path(".."), "the working folder"),
]


@pytest.mark.parametrize(("make", "fragment"), [(m, f) for _, m, f in OVERLAPS], ids=[i for i, _, _ in OVERLAPS])
@pytest.mark.parametrize("command", ["run", "simulate", "bench"])
def test_an_output_may_not_overlap_an_input_or_the_working_folder(
    command, make, fragment, tmp_path, capsys, monkeypatch
):
    root = tmp_path / "work"
    root.mkdir()
    inst = _copy_instance(root)
    scen = _scenario_on(root, inst)
    cwd = tmp_path / "here"
    cwd.mkdir()
    (cwd / "mine.txt").write_text("mine")
    monkeypatch.chdir(cwd)
    case = {"instance": inst, "scenario": scen, "root": root}
    out = make(case)
    if command == "simulate" and make(case) == scen.parent:
        fragment = "holds files pyroswarm did not write"  # simulate reads no scenario: the folder is a user's
    argv = {
        "run": ["run", "--scenario", str(scen), "--planner", "greedy"],
        "simulate": ["simulate", "--instance", str(inst), "--hours", "1", "--ignition", "95"],
        "bench": ["bench", "--scenarios", str(scen), "--planners", "none", "--seeds", "1", "--workers", "1"],
    }
    before = snapshot(tmp_path)
    code = main(argv[command] + ["--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert fragment in err, err
    assert snapshot(tmp_path) == before


def test_a_bundled_instance_and_the_package_are_inputs_too(tmp_path, capsys):
    from pyroswarm.fire.landscape import bundled_instance_dir

    folder = bundled_instance_dir("Sub20x20")
    before = snapshot(folder)
    refused(capsys, SIM + ["--out", str(folder)], "")
    refused(capsys, SIM + ["--out", str(folder / "sub")], "lies inside")
    assert snapshot(folder) == before


# -- file outputs ----------------------------------------------------------------------------------
def _specials(tmp_path):
    import socket

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    sock_path = Path(tempfile.mkdtemp(prefix="ps")) / "s"  # a socket's path must be short (108 bytes)
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))  # a socket file; never a real device: a regression must not replace /dev/null
    sock.close()
    link = tmp_path / "link.json"
    (tmp_path / "target.json").write_text("{}")
    link.symlink_to(tmp_path / "target.json")
    folder = tmp_path / "folder"
    folder.mkdir()
    return {
        "fifo": (fifo, "is a FIFO"),
        "socket": (sock_path, "is a socket"),
        "symlink": (link, "symbolic link"),
        "folder": (folder, "is a folder"),
    }


@pytest.mark.parametrize("kind", ["fifo", "socket", "symlink", "folder"])
@pytest.mark.parametrize("command", ["plan", "dataset", "train"])
def test_file_outputs_refuse_special_files_before_any_work(command, kind, tmp_path, capsys):
    path, fragment = _specials(tmp_path)[kind]
    argv = {
        "plan": ["plan", "--scenario", "forest20-c", "--planner", "mip-ccro"],
        "dataset": ["dataset", "--environments", "1", "--fires", "1"],
        "train": ["train", "--model", "s", "--data", str(tmp_path / "none.npz")],
    }[command]
    refused(capsys, argv + ["--out", str(path)], fragment)
    assert (tmp_path / "target.json").read_text() == "{}"
    if kind == "fifo":
        assert path.is_fifo()


def test_plan_out_is_checked_before_the_solve_and_locked(tmp_path, capsys, monkeypatch):
    import pyroswarm.plan.planners as planners

    calls = []
    real = planners.solve
    monkeypatch.setattr(planners, "solve", lambda *a, **k: calls.append(1) or real(*a, **k))
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    refused(capsys, ["plan", "--scenario", "forest20-c", "--planner", "greedy", "--out", str(fifo)], "is a FIFO")
    fifo.unlink()
    assert calls == []  # refused before any solve
    scen = tmp_path / "s.toml"
    scen.write_text(bundled_scenarios()["forest20-c"].read_text())
    refused(capsys, ["plan", "--scenario", str(scen), "--planner", "greedy", "--out", str(scen)], "is an input")
    assert scen.read_text() == bundled_scenarios()["forest20-c"].read_text() and calls == []
    out = tmp_path / "plan.json"
    assert main(["plan", "--scenario", "forest20-c", "--planner", "greedy", "--out", str(out)]) == 0
    assert out.read_text().startswith("{") and calls == [1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json", "s.toml"]  # no temporary file left


def test_train_may_not_write_over_its_own_dataset(tmp_path, capsys):
    pytest.importorskip("torch")
    data = tmp_path / "d.npz"
    data.write_bytes(b"dataset bytes")
    refused(capsys, ["train", "--model", "s", "--data", str(data), "--out", str(data)], "is an input")
    assert data.read_bytes() == b"dataset bytes"


# -- stale staging ---------------------------------------------------------------------------------
def test_stale_staging_of_a_killed_run_is_removed_by_the_next_run(tmp_path, capsys):
    out = tmp_path / "res"
    for name in (".res.pyroswarm-staging-4242", ".res.pyroswarm-old-4243"):
        (tmp_path / name / "Grids").mkdir(parents=True)
    (tmp_path / ".res.pyroswarm-tmp-4244").write_text("half")
    (tmp_path / ".res.mine").write_text("a user's hidden file: not ours")  # not our pattern: kept
    assert main(SIM + ["--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [".res.mine", "res"]


def test_a_kill_between_the_two_renames_gives_the_old_result_back(tmp_path):
    out = tmp_path / "res"
    assert main(SIM + ["--out", str(out)]) == 0
    old = tmp_path / ".res.pyroswarm-old-777"
    out.rename(old)  # what a kill -9 between the swap's renames leaves
    staging = tmp_path / ".res.pyroswarm-staging-777"
    staging.mkdir()
    outputs.lock_output(out)
    try:
        outputs.clean_stale(out)
    finally:
        outputs.release_outputs(out)
    assert (out / "simulate.json").exists() and outputs.foreign_files(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_an_interrupt_while_the_gifs_are_written_keeps_the_old_output_whole(tmp_path, capsys, monkeypatch):
    out = tmp_path / "res"
    assert main(SIM + ["--out", str(out)]) == 0
    before = snapshot(out)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    import pyroswarm.report.animation as animation

    monkeypatch.setattr(animation, "write_gifs", interrupted)
    assert (
        main(["simulate", "--instance", "Sub20x20", "--hours", "3", "--ignition", "96", "--gif", "--out", str(out)])
        == 130
    )
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_files_added_during_a_run_keep_both_the_files_and_the_new_result(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    with (
        pytest.raises(Exception, match="files were added to it during the run") as info,
        outputs.staged_output(out) as tmp,
    ):
        (tmp / "new.txt").write_text("new result")
        (out / "theirs.txt").write_text("a user's file, saved while the run went on")
    assert (out / "theirs.txt").exists()
    assert (tmp / "new.txt").read_text() == "new result" and str(tmp) in str(info.value)


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_output_modes_follow_the_umask(umask, tmp_path):
    old = os.umask(umask)
    try:
        assert main(SIM + ["--out", str(tmp_path / "res")]) == 0
        assert main(RUN + ["--out", str(tmp_path / "run")]) == 0
    finally:
        os.umask(old)
    for p in [tmp_path / "res", tmp_path / "res" / "Grids" / "Grids1", tmp_path / "run"]:
        assert p.stat().st_mode & 0o777 == 0o777 & ~umask, p
    for p in [tmp_path / "res" / "simulate.json", tmp_path / "run" / "summary.json"]:
        assert p.stat().st_mode & 0o777 == 0o666 & ~umask, p


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_signal_during_the_swap_waits_until_both_renames_are_done(signame, tmp_path):
    import signal
    import threading

    sig = getattr(signal, signame)
    seen = []

    def handler(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt

    old = signal.signal(sig, handler)
    worker = threading.Thread(target=time_sleep, args=(0.5,))  # another thread, as BLAS or SCIP's watcher
    worker.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            with outputs._signals_held():
                os.kill(os.getpid(), sig)
                for _ in range(1000):  # bytecodes run: an unheld handler would have fired by now
                    pass
                (tmp_path / "a").write_text("first rename")
                assert seen == []  # held: nothing raised between the renames
                (tmp_path / "b").write_text("second rename")
        assert seen == [sig] and (tmp_path / "b").exists()  # handed to the old handler after the block
    finally:
        signal.signal(sig, old)
        worker.join()


def time_sleep(s):
    import time

    time.sleep(s)


def test_an_interrupt_as_the_staging_folder_appears_leaves_none_behind(tmp_path):
    out = tmp_path / "res"
    with pytest.raises(KeyboardInterrupt):
        with outputs.staged_output(out) as tmp:
            assert tmp.is_dir()
            raise KeyboardInterrupt
    outputs._STAGING.add(tmp_path / ".res.pyroswarm-staging-1")  # as if the interrupt beat the clean-up
    (tmp_path / ".res.pyroswarm-staging-1").mkdir()
    outputs.release_outputs()
    assert list(tmp_path.iterdir()) == []
