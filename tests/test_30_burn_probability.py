"""`simulate --burn-probability`: the share of runs that burned each cell, as grids GIS tools read."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pyroswarm.fire.io import read_ascii_grid
from pyroswarm.fire.landscape import load_instance


def _final_grid(folder, k: int, hours: int) -> np.ndarray:
    return np.loadtxt(folder / "Grids" / f"Grids{k}" / f"ForestGrid{hours:02d}.csv", delimiter=",")


def test_burn_probability_is_the_share_of_runs_that_burned_each_cell(tmp_path):
    runs = tmp_path / "runs.csv"
    runs.write_text("ignition,weather,seed\n155,,0\n219,,1\n279,,2\n")
    out = tmp_path / "bp"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pyroswarm",
            "simulate",
            "--instance",
            "Sub20x20",
            "--hours",
            "4",
            "--runs",
            str(runs),
            "--burn-probability",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    grid = read_ascii_grid(out / "BurnProbability.asc")
    finals = np.stack([_final_grid(out, k, 4) for k in (1, 2, 3)])
    np.testing.assert_allclose(grid.data, finals.mean(axis=0), atol=1e-6)  # each run's own written grid
    assert 0 <= grid.data.min() and grid.data.max() <= 1 and grid.data.max() > 0
    lsc = load_instance("Sub20x20")
    assert grid.cellsize == lsc.cell_size_m and (grid.xll, grid.yll) == pytest.approx((lsc.xll, lsc.yll))
    assert (out / "BurnProbability.png").stat().st_size > 1000
    rasterio = pytest.importorskip("rasterio")
    with rasterio.open(out / "BurnProbability.tif") as src:
        np.testing.assert_allclose(src.read(1), grid.data, atol=1e-6)
        assert src.transform.c == pytest.approx(lsc.xll)


def test_without_the_flag_nothing_extra_is_written(tmp_path):
    out = tmp_path / "plain"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pyroswarm",
            "simulate",
            "--instance",
            "Sub20x20",
            "--hours",
            "2",
            "--ignition",
            "155",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert not list(out.glob("BurnProbability*"))


@pytest.mark.parametrize("numbering", [[], ["--grid-numbering", "cell2fire", "--final-grid"]])
def test_grids_final_writes_only_the_last_grid_file_of_all(tmp_path, numbering):
    """--grids final: the one file --grids all writes last, byte for byte; --grids none: no Grids."""
    base = [
        sys.executable,
        "-m",
        "pyroswarm",
        "simulate",
        "--instance",
        "Sub20x20",
        "--hours",
        "5",
        "--ignition",
        "155",
        *numbering,
    ]
    outs = {}
    for which in ("all", "final", "none"):
        outs[which] = tmp_path / which
        r = subprocess.run([*base, "--grids", which, "--out", str(outs[which])], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    every = sorted((outs["all"] / "Grids" / "Grids1").iterdir())
    only = list((outs["final"] / "Grids" / "Grids1").iterdir())
    assert len(every) > 1 and [p.name for p in only] == [every[-1].name]
    assert only[0].read_bytes() == every[-1].read_bytes()
    assert not (outs["none"] / "Grids").exists() and (outs["none"] / "simulate.json").exists()
