"""Bad numbers on the command line: each a one-line error naming the option, exit 2, before any work
(nothing written)."""

from __future__ import annotations

import pytest

from pyroswarm.cli import main
from pyroswarm.errors import InputError

PROBES = [
    (["simulate", "--instance", "Sub20x20", "--hours", "2", "--seed", "-1"], "--seed must be in 0..4294967295"),
    (["simulate", "--instance", "Sub20x20", "--hours", "2", "--seed", str(2**32)], "--seed must be in 0..4294967295"),
    (["simulate", "--instance", "Sub20x20", "--hours", "-3"], "--hours must be in 0..10000"),
    (["simulate", "--instance", "Sub20x20", "--hours", "1000000"], "--hours must be in 0..10000"),
    (["simulate", "--instance", "Sub20x20", "--hours", "2", "--ros-cv", "nan"], "--ros-cv must be a finite number"),
    (
        ["plan", "--scenario", "forest20-c", "--planner", "greedy", "--time-limit", "inf"],
        "--time-limit must be a finite number",
    ),
    (["plan", "--scenario", "forest20-c", "--planner", "greedy", "--time-limit", "0"], "--time-limit must be > 0"),
    (["plan", "--scenario", "forest20-c", "--planner", "greedy", "--gap", "-0.1"], "--gap must be in [0, 1)"),
    (["plan", "--scenario", "forest20-c", "--planner", "greedy", "--gap", "2"], "--gap must be in [0, 1)"),
    (["plan", "--scenario", "forest20-c", "--planner", "greedy", "--gap", "nan"], "--gap must be a finite number"),
    (["run", "--scenario", "forest20-c", "--planner", "greedy", "--seed", "-5"], "--seed must be in"),
    (["bench", "--scenarios", "forest20-c", "--planners", "none", "--seeds", "0"], "--seeds must be in 1.."),
    (["bench", "--scenarios", "forest20-c", "--planners", "none", "--workers", "0"], "--workers must be in 1.."),
    (["dataset", "--environments", "0", "--out", "d.npz"], "--environments must be in 1.."),
    (["dataset", "--kw-per-drop", "-4000", "--out", "d.npz"], "--kw-per-drop must be > 0"),
    (["train", "--model", "s", "--data", "d.npz", "--layers", "0", "--out", "m.pt"], "--layers must be in 1.."),
    (["train", "--model", "s", "--data", "d.npz", "--hidden-u", "0", "--out", "m.pt"], "--hidden-u must be in 1.."),
    (
        ["train", "--model", "s", "--data", "d.npz", "--time-budget", "inf", "--out", "m.pt"],
        "--time-budget must be a finite number",
    ),
]


@pytest.mark.parametrize(("argv", "fragment"), PROBES, ids=[" ".join(a[:1] + a[-2:]) for a, _ in PROBES])
def test_bad_numbers_are_one_line_errors_before_any_work(argv, fragment, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(argv + (["--out", str(tmp_path / "out")] if argv[0] in ("simulate", "run", "bench") else []))
    err = capsys.readouterr().err
    assert code == 2, err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written


BINARY = bytes(range(256)) * 4  # not UTF-8 text


@pytest.mark.parametrize("victim", ["Forest.asc", "Data.csv", "fbp_lookup_table.csv", "Weather.csv"])
def test_binary_instance_files_are_one_line_errors(victim, instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    (folder / victim).write_bytes(BINARY)
    code = main(
        ["simulate", "--instance", str(folder), "--hours", "2", "--ignition", "95", "--out", str(tmp_path / "out")]
    )
    err = capsys.readouterr().err
    assert code == 2 and victim in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_binary_scenario_and_runs_files_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "s.toml").write_bytes(BINARY)
    out = str(tmp_path / "o")
    assert main(["run", "--scenario", str(tmp_path / "s.toml"), "--planner", "greedy", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "s.toml: not a UTF-8 text file" in err and len(err.strip().splitlines()) == 1
    (tmp_path / "runs.csv").write_bytes(BINARY)
    assert (
        main(
            [
                "simulate",
                "--instance",
                "Sub20x20",
                "--hours",
                "2",
                "--runs",
                str(tmp_path / "runs.csv"),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "runs.csv" in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "command",
    [
        ["simulate", "--instance", "Sub20x20", "--hours", "2", "--ignition", "95"],
        ["run", "--scenario", "forest20-c", "--planner", "greedy"],
        ["bench", "--scenarios", "forest20-c", "--planners", "none", "--seeds", "1", "--workers", "1"],
        ["demo"],
    ],
)
def test_out_that_is_a_file_or_unwritable_is_refused_before_any_work(command, tmp_path, capsys):
    victim = tmp_path / "results"
    victim.write_text("keep me\n")
    assert main(command + ["--out", str(victim)]) == 2
    err = capsys.readouterr().err
    assert "exists and is not a folder" in err and len(err.strip().splitlines()) == 1
    assert victim.read_text() == "keep me\n" and sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert main(command + ["--out", str(victim / "below")]) == 2  # under a file
    assert "is a file" in capsys.readouterr().err
    assert main(command + ["--out", ""]) == 2
    assert "empty string" in capsys.readouterr().err


def test_dataset_and_train_refuse_a_folder_as_their_file(tmp_path, capsys):
    assert main(["dataset", "--environments", "1", "--out", str(tmp_path)]) == 2
    assert "is a folder, expected a file path" in capsys.readouterr().err
    assert main(["train", "--model", "s", "--data", "x.npz", "--out", str(tmp_path)]) == 2
    assert "is a folder, expected a file path" in capsys.readouterr().err


def test_output_limits_and_the_flag_past_them(tmp_path, monkeypatch, capsys):
    import pyroswarm.cli_data as cli

    monkeypatch.setattr(cli, "MAX_GRID_FILES", 5)
    argv = ["simulate", "--instance", "Sub20x20", "--hours", "5", "--ignition", "95", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "would write 6 grid files" in err and "--no-limits" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
    assert main(argv + ["--no-limits"]) == 0, capsys.readouterr().err
    assert len(list((tmp_path / "o" / "Grids" / "Grids1").iterdir())) == 6
    # the default limits refuse what would have written a million files
    monkeypatch.undo()
    assert (
        main(
            [
                "simulate",
                "--instance",
                "Sub20x20",
                "--hours",
                "10000",
                "--runs",
                str(many_runs(tmp_path)),
                "--out",
                str(tmp_path / "p"),
            ]
        )
        == 2
    )
    assert "would write 1,000,100 grid files" in capsys.readouterr().err


def many_runs(tmp_path):
    p = tmp_path / "runs.csv"
    p.write_text("ignition,weather\n" + "95,\n" * 100)
    return p


def test_disk_full_and_out_of_memory_are_one_line_errors_and_keep_old_outputs(tmp_path, monkeypatch, capsys):
    import errno
    from pathlib import Path

    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("earlier result")
    from pyroswarm.outputs import MANIFEST, write_manifest

    write_manifest(out)  # an earlier result of pyroswarm's own
    real = Path.write_text

    def full(self, *a, **k):  # the disk fills up when the run folder's CSVs are written
        if self.suffix == ".csv":
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    code = main(["run", "--scenario", "forest20-c", "--planner", "greedy", "--out", str(out)])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error" in line]  # the other lines are the slots' progress
    assert code == 2 and len(errors) == 1 and "No space left on device" in errors[0] and "Traceback" not in err, err
    assert sorted(x.name for x in out.iterdir()) == [MANIFEST, "keep.txt"]
    assert sorted(x.name for x in tmp_path.iterdir()) == ["run"]  # no staging folder left
    monkeypatch.setattr(Path, "write_text", real)

    import pyroswarm.fire as fire

    def huge(*a, **k):
        raise MemoryError

    monkeypatch.setattr(fire, "load_instance", huge)
    code = main(["simulate", "--instance", "Sub20x20", "--hours", "2", "--out", str(tmp_path / "s")])
    err = capsys.readouterr().err
    assert code == 2 and "out of memory" in err and len(err.strip().splitlines()) == 1


BLOCKED = """
import sys
for name in sys.argv[1].split(","):
    sys.modules[name] = None  # as if the optional extra were not installed
from pyroswarm.cli import main
from pyroswarm.errors import InputError
sys.exit(main(sys.argv[2:]))
"""


def without(modules: str, *argv: str, cwd=None):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-c", BLOCKED, modules, *argv], capture_output=True, text=True, cwd=cwd, timeout=300
    )


@pytest.mark.slow
def test_planning_needs_neither_torch_nor_pygad(tmp_path):
    """torch and PyGAD are extras: plan and run with the shipped surrogate work without them, and the
    commands that need them say which extra to install, in one line."""
    r = without("torch,pygad", "plan", "--scenario", "forest20-c", "--planner", "mip-ccro", "--time-limit", "10")
    assert r.returncode == 0 and "status optimal" in r.stdout, r.stderr
    r = without("torch,pygad", "run", "--scenario", "forest20-c", "--planner", "greedy", "--out", str(tmp_path / "r"))
    assert r.returncode == 0, r.stderr
    r = without("torch", "train", "--model", "sq", "--data", "d.npz", "--out", str(tmp_path / "m.pt"))
    assert r.returncode == 2 and "pip install 'pyroswarm[train]'" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = without("torch", "evaluate", "--model", "sq", "--data", "d.npz")
    assert r.returncode == 2 and "evaluate needs PyTorch" in r.stderr
    r = without("pygad", "plan", "--scenario", "forest20-c", "--planner", "ga")
    assert r.returncode == 2 and "pip install 'pyroswarm[ga]'" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_terrain_column_missing_from_data_csv_comes_from_its_grid(instance_copy):
    """A Data.csv without the slope columns no longer means flat ground when slope.asc is there."""
    import csv

    import numpy as np

    from pyroswarm.fire import load_instance
    from pyroswarm.fire.io import read_ascii_grid

    folder = instance_copy("Sub20x20")
    rows = list(csv.reader((folder / "Data.csv").open()))
    keep = [k for k, h in enumerate(rows[0]) if h not in ("ps", "saz")]
    (folder / "Data.csv").write_text("\n".join(",".join(r[k] for k in keep if k < len(r)) for r in rows) + "\n")
    lsc = load_instance(folder)
    want = read_ascii_grid(folder / "slope.asc").data.reshape(-1)
    assert np.array_equal(lsc.slope_pct, want) and lsc.slope_pct.any()
    assert np.array_equal(lsc.aspect_deg, read_ascii_grid(folder / "saz.asc").data.reshape(-1))
    # and a grid holding nan is an error naming it
    text = (folder / "slope.asc").read_text().splitlines()
    text[-1] = " ".join(["nan"] + text[-1].split()[1:])
    (folder / "slope.asc").write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match=r"slope.asc: values must be finite numbers, got nan \(first at row 19"):
        load_instance(folder)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (
            ["bench", "--scenarios", "forest20-a", "--planners", ""],
            "--planners: expected comma-separated names, got ''",
        ),
        (["bench", "--scenarios", "forest20-a,,", "--planners", "none"], "--scenarios: expected comma-separated names"),
        (["bench", "--scenarios", "", "--planners", "none"], "--scenarios: expected comma-separated names"),
        (["run", "--scenario", "", "--planner", "none"], "scenario: expected a file path or a bundled scenario name"),
    ],
)
def test_empty_names_are_errors_not_defaults(argv, fragment, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("content", [b"", b"x", bytes(range(256)), b"PK\x03\x04broken"])
def test_a_garbage_model_file_is_one_line(content, tmp_path, capsys):
    (tmp_path / "m.pt").write_bytes(content)
    assert main(["evaluate", "--model", str(tmp_path / "m.pt"), "--data", str(tmp_path / "d.npz")]) == 2
    err = capsys.readouterr().err
    assert "m.pt: not a pyroswarm model" in err and len(err.strip().splitlines()) == 1, err
