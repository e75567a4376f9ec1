"""Readers and writers of Cell2Fire files: good files parse, bad ones give errors naming file and line."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from pyroswarm.errors import InputError
from pyroswarm.fire import io

GRID = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 100\nNODATA_value -9999\n1 2 3\n4 5 6\n"


def test_ascii_grid_reads_rows_from_the_top(tmp_path):
    p = tmp_path / "g.asc"
    p.write_text(GRID.replace("ncols 3", "ncols\t3"))
    g = io.read_ascii_grid(p)
    assert g.data.tolist() == [[1, 2, 3], [4, 5, 6]]
    assert g.cellsize == 100 and g.nodata == -9999


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (GRID.replace("cellsize 100\n", ""), "lacks 'cellsize'"),
        (GRID.replace("ncols 3", "ncols three"), "g.asc:1: header ncols must be a number"),
        (GRID.replace("4 5 6", "4 5"), "g.asc:8: expected 3 values in grid row 2, got 2"),
        (GRID.replace("4 5 6", "4 x 6"), "g.asc:8: grid values must be numbers, got 'x'"),
        (GRID.replace("4 5 6\n", ""), "expected 2 grid rows (nrows), got 1"),
        (GRID.replace("cellsize 100", "cellsize -5"), "cellsize must be positive"),
    ],
)
def test_ascii_grid_errors_name_file_and_line(tmp_path, text, fragment):
    p = tmp_path / "g.asc"
    p.write_text(text)
    with pytest.raises(InputError) as exc:
        io.read_ascii_grid(p)
    assert fragment in str(exc.value)
    assert "\n" not in str(exc.value)


def test_weather_table_and_its_errors(tmp_path):
    p = tmp_path / "w.csv"
    p.write_text("Scenario,datetime,WS,WD,FFMC,BUI\nJCB,x,10,270,90,60\nJCB,y,12.5,280,91,61\n")
    t = io.read_weather_table(p)
    assert t["WS"].tolist() == [10, 12.5] and t["WD"].tolist() == [270, 280]
    p.write_text("Scenario,datetime,WS,FFMC,BUI\nJCB,x,10,90,60\n")
    with pytest.raises(InputError, match=r"w.csv: weather file lacks column\(s\) WD"):
        io.read_weather_table(p)
    p.write_text("Scenario,datetime,WS,WD,FFMC,BUI\nJCB,x,10,270,90,60\nJCB,y,fast,280,91,61\n")
    with pytest.raises(InputError, match=r"w.csv:3: column WS must be a number, got 'fast'"):
        io.read_weather_table(p)
    p.write_text("Scenario,datetime,WS,WD,FFMC,BUI\n")
    with pytest.raises(InputError, match="no rows"):
        io.read_weather_table(p)


def test_lookup_and_ignitions(tmp_path):
    p = tmp_path / "fbp.csv"
    p.write_text("grid_value,export_value,descriptive_name,fuel_type\n1,1,Spruce,C-1\n101,101,NF,Non-fuel\n")
    assert io.read_fbp_lookup(p) == {1: "C-1", 101: "Non-fuel"}
    q = tmp_path / "ign.csv"
    q.write_text("Year,Ncell\n1,970\n2,320\n")
    assert io.read_ignition_points(q) == [970, 320]
    q.write_text("Year,Ncell\n1,abc\n")
    with pytest.raises(InputError, match="ign.csv:2: Ncell must be an integer"):
        io.read_ignition_points(q)


def test_forest_grid_round_trip(tmp_path):
    frames = np.random.default_rng(0).random((3, 4, 5)) < 0.5
    io.write_grids(tmp_path / "G", frames)
    text = (tmp_path / "G" / "ForestGrid01.csv").read_text()
    assert text.splitlines()[0] == ",".join(str(int(v)) for v in frames[1, 0])
    for t in range(3):
        assert (io.read_forest_grid(tmp_path / "G" / f"ForestGrid{t:02d}.csv") == frames[t]).all()


def _slow_grid(path):
    """The line-by-line parse (the fast path switched off)."""
    from unittest import mock

    with mock.patch.object(io, "_fast_grid_body", return_value=None):
        return io.read_ascii_grid(path)


def test_ascii_grid_fast_path_equals_the_line_by_line_parse(tmp_path):
    rng = np.random.default_rng(0)
    for k in range(20):
        rows, cols = int(rng.integers(1, 30)), int(rng.integers(1, 30))
        vals = np.round(rng.normal(0, 1000, size=(rows, cols)), int(rng.integers(0, 4)))
        vals[rng.random((rows, cols)) < 0.1] = -9999
        text = (
            f"ncols {cols}\nnrows {rows}\nxllcorner 0\nyllcorner 0\ncellsize 30\nNODATA_value -9999\n"
            + "\n".join(" ".join(f"{v:g}" for v in r) for r in vals)
            + ("\n" if k % 2 else "")
        )
        p = tmp_path / f"g{k}.asc"
        p.write_text(text.replace("\n", "\r\n") if k % 3 == 0 else text)
        fast, slow = io.read_ascii_grid(p), _slow_grid(p)
        assert np.array_equal(fast.data, slow.data) and fast.data.shape == (rows, cols)
        assert (fast.cellsize, fast.nodata) == (slow.cellsize, slow.nodata)
    # a comment sign is not a number on either path
    p = tmp_path / "c.asc"
    p.write_text(GRID.replace("4 5 6", "4 5 # 6"))
    with pytest.raises(InputError, match="expected 3 values in grid row 2, got 4"):
        io.read_ascii_grid(p)


@pytest.mark.parametrize(
    "parser, newline, last", [("numpy", "\n", "\n"), ("numpy", "\r\n", ""), ("pandas", "\n", "\n")]
)
def test_numeric_columns_fast_path_equals_the_line_by_line_parse(tmp_path, monkeypatch, parser, newline, last):
    from pyroswarm.fire.io import read_data_csv
    from pyroswarm.fire.landscape import DATA_RANGES

    rng = np.random.default_rng(1)
    n = 300
    lines = ["fueltype,lat,mon,lon,elev,ps,saz,gfl,cur,time"]
    for k in range(n):
        f = [
            ("C1", "NF", "O1a")[k % 3],
            "" if k % 13 == 0 else "51.6",
            "",
            "-115.6",
            f"{rng.uniform(1000, 2000):.1f}",
            "" if k % 7 == 0 else f"{rng.uniform(0, 40):.0f}",
            f"{rng.uniform(0, 360):.0f}",
            "" if k % 2 else "0.35",
            "" if k % 5 else "60",
            "20",
        ]
        if k % 17 == 0:
            f[0] = ""  # an empty first field
        if k % 11 == 0:
            f = f[:-1]  # a short row, as some Cell2Fire Data.csv files have
        lines.append(",".join(f))
    p = tmp_path / "Data.csv"
    p.write_bytes((newline.join(lines) + last).encode())
    monkeypatch.setattr(io, "FAST_CSV_BYTES", 1 << 40)
    slow = read_data_csv(p, n, DATA_RANGES)
    monkeypatch.setattr(io, "FAST_CSV_BYTES", 0)
    monkeypatch.setattr(io, "PANDAS_CSV_BYTES", 0 if parser == "pandas" else 1 << 40)
    if parser == "numpy":  # the numpy path runs, without pandas
        monkeypatch.setitem(sys.modules, "pandas", None)
    assert io.read_numeric_columns(p, ("ps", "elev")) is not None  # the fast path does run
    fast = read_data_csv(p, n, DATA_RANGES)
    assert sorted(fast) == sorted(slow)
    for key in slow:
        assert np.array_equal(fast[key], slow[key], equal_nan=True), key
    # a value that is not a number: the fast path gives up, the careful one names the line
    p.write_text("\n".join(lines[:5] + [lines[5].replace("51.6", "north")] + lines[6:]) + "\n")
    assert io.read_numeric_columns(p, ("lat",)) is None
    with pytest.raises(InputError, match=r"Data.csv:6: column lat must be a number, got 'north'"):
        read_data_csv(p, n, DATA_RANGES)
