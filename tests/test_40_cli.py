"""`pyroswarm simulate` end to end, and every bad-input case: exit 2, one line, nothing half-written."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.fire import io
from pyroswarm.outputs import MANIFEST, write_manifest


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_single_run_writes_cell2fire_grids(tmp_path, capsys, reference):
    ref = reference["Sub40x40"]
    code, out, err = run(
        capsys,
        "simulate",
        "--instance",
        "Sub40x40",
        "--hours",
        8,
        "--ignition",
        ref["ignition_cell"][0],
        "--weather",
        ref["weather_file"][0],
        "--seed",
        1,
        "--out",
        tmp_path,
        "--gif",
    )
    assert code == 0, err
    files = sorted(p.name for p in (tmp_path / "Grids" / "Grids1").iterdir())
    assert files == [f"ForestGrid{t:02d}.csv" for t in range(9)]
    for t in range(9):
        assert np.array_equal(
            io.read_forest_grid(tmp_path / "Grids" / "Grids1" / f"ForestGrid{t:02d}.csv"),
            ref["grids"][0, t].astype(bool),
        )
    assert (tmp_path / "Animations" / "Animation1.gif").stat().st_size > 1000
    import imageio.v3 as iio

    gif = iio.imread(tmp_path / "Animations" / "Animation1.gif", index=None)
    assert gif.shape[0] == 9 and gif.shape[1] > 40 * 2  # a frame per hour, with room for its time and key
    assert (gif[:, :14, :60] < 60).all(axis=3).any(axis=(1, 2)).all()  # every frame stamped (dark text, top)
    assert not np.array_equal(gif[1, :14], gif[5, :14])  # ... with its own time
    assert (tmp_path / "simulate.json").exists()
    assert "run 1: ignition" in out


def test_simulate_batch_reproduces_all_reference_runs(tmp_path, capsys, reference):
    ref = reference["Sub20x20"]
    runs = tmp_path / "runs.csv"
    runs.write_text(
        "ignition,weather,seed\n"
        + "".join(
            f"{c},{w},{s}\n" for c, w, s in zip(ref["ignition_cell"], ref["weather_file"], ref["seed"], strict=True)
        )
    )
    code, _, err = run(
        capsys, "simulate", "--instance", "Sub20x20", "--hours", 8, "--runs", runs, "--seed", 0, "--out", tmp_path / "o"
    )
    assert code == 0, err
    for k in range(len(ref["seed"])):
        for t in (0, 4, 8):
            g = io.read_forest_grid(tmp_path / "o" / "Grids" / f"Grids{k + 1}" / f"ForestGrid{t:02d}.csv")
            assert np.array_equal(g, ref["grids"][k, t].astype(bool)), (k, t)


def test_simulate_same_seed_same_grids_with_noise(tmp_path, capsys):
    outs = []
    for k, seed in enumerate((4, 4, 5, 6, 7)):
        d = tmp_path / str(k)
        code, _, err = run(
            capsys,
            "simulate",
            "--instance",
            "400cellsC1",
            "--hours",
            6,
            "--ignition",
            210,
            "--ros-cv",
            1.0,
            "--seed",
            seed,
            "--out",
            d,
        )
        assert code == 0, err
        outs.append((d / "Grids" / "Grids1" / "ForestGrid06.csv").read_text())
    assert outs[0] == outs[1]
    assert any(o != outs[0] for o in outs[2:])


def _bad(tmp_path, capsys, *args):
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    (out / "keep.txt").write_text("earlier result")
    write_manifest(out)  # an earlier result of pyroswarm's, which a failed run must leave whole
    code, stdout, err = run(capsys, *args, "--out", out)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pyroswarm simulate: error: "), err
    assert "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "keep.txt"]  # nothing written, nothing lost
    return lines[0]


def test_bad_ascii_header(tmp_path, capsys, instance_copy):
    folder = instance_copy("Sub20x20")
    text = (folder / "Forest.asc").read_text().replace("cellsize", "cellsz")
    (folder / "Forest.asc").write_text(text)
    msg = _bad(tmp_path, capsys, "simulate", "--instance", folder, "--hours", 2)
    assert "Forest.asc" in msg and "cellsize" in msg


def test_bad_ascii_row(tmp_path, capsys, instance_copy):
    folder = instance_copy("Sub20x20")
    lines = (folder / "Forest.asc").read_text().splitlines()
    lines[8] = " ".join(lines[8].split()[:-1])
    (folder / "Forest.asc").write_text("\n".join(lines) + "\n")
    msg = _bad(tmp_path, capsys, "simulate", "--instance", folder, "--hours", 2)
    assert "Forest.asc:9: expected 20 values in grid row 3, got 19" in msg


def test_fuel_missing_from_lookup(tmp_path, capsys, instance_copy):
    folder = instance_copy("Sub20x20")
    lines = (folder / "fbp_lookup_table.csv").read_text().splitlines()
    (folder / "fbp_lookup_table.csv").write_text("\n".join(l for l in lines if not l.startswith("31,")) + "\n")
    msg = _bad(tmp_path, capsys, "simulate", "--instance", folder, "--hours", 2)
    assert "fuel code 31" in msg and "fbp_lookup_table.csv" in msg


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("Scenario,datetime,WS,FFMC,BUI\nJCB,x,10,90,60\n", "lacks column(s) WD"),
        ("Scenario,datetime,WS,WD,FFMC,BUI\nJCB,x,10,270,ninety,60\n", "bad.csv:2: column FFMC must be a number"),
    ],
)
def test_bad_weather(tmp_path, capsys, content, fragment):
    w = tmp_path / "bad.csv"
    w.write_text(content)
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub20x20", "--hours", 1, "--weather", w)
    assert fragment in msg


def test_ignition_out_of_range_and_on_nonfuel(tmp_path, capsys):
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub20x20", "--hours", 1, "--ignition", 401)
    assert "cell 401 is out of range for Sub20x20 (expected 1..400)" in msg
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub40x40", "--hours", 1, "--ignition", 1)
    assert "cell 1 (row 0, col 0) of Sub40x40 is non-fuel" in msg


def test_more_hours_than_weather_rows(tmp_path, capsys):
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub40x40", "--hours", 9, "--ignition", 1065)
    assert "Sub40x40/Weather.csv: has 7 hourly rows, which cover 7 h of fire" in msg and "--hold-weather" in msg
    code, _, err = run(
        capsys,
        "simulate",
        "--instance",
        "Sub40x40",
        "--hours",
        9,
        "--ignition",
        1065,
        "--hold-weather",
        "--out",
        tmp_path / "held",
    )
    assert code == 0, err
    assert (tmp_path / "held" / "Grids" / "Grids1" / "ForestGrid09.csv").exists()


def test_bad_runs_file(tmp_path, capsys):
    runs = tmp_path / "runs.csv"
    runs.write_text("ignition,weather\n359,Weathers/Weather3.csv\n9999,Weathers/Weather3.csv\n")
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub20x20", "--hours", 2, "--runs", runs)
    assert "runs.csv:3: cell 9999 is out of range" in msg
    runs.write_text("cell,weather\n359,Weathers/Weather3.csv\n")
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub20x20", "--hours", 2, "--runs", runs)
    assert "expected columns ignition,weather[,seed]" in msg
    runs.write_text("ignition,weather\n359,Weathers/Nope.csv\n")
    msg = _bad(tmp_path, capsys, "simulate", "--instance", "Sub20x20", "--hours", 2, "--runs", runs)
    assert "weather file Weathers/Nope.csv: not found" in msg


def test_console_script_exit_code_and_help(tmp_path):
    exe = [sys.executable, "-m", "pyroswarm.cli"]
    r = subprocess.run(
        [*exe, "simulate", "--instance", "Nowhere", "--hours", "2", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    r = subprocess.run([*exe, "simulate", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--runs" in r.stdout
