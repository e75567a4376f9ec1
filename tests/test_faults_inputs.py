"""Inputs read safely: one probe table per kind of fault a user's files can hold. Named pipes,
devices and folders where a file belongs; byte order marks; grid headers and bodies that are not
finite; fuel lookups with a code twice or a code that is not an integer; weather out of range; TOML
nested past the parser's recursion; names with control characters; values in range that break the
arithmetic of drop counts or the solver's input.

Each fault goes through the CLI where it can: exit 2 (3 for the solver), one line on stderr naming
the file or key, no traceback, no --out written. The named-pipe probes run the command in a child
process with a timeout, so one that blocks fails instead of hanging the suite."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import load_scenario, toml_text
from pyroswarm.errors import InputError, SolverError
from pyroswarm.fire import io
from pyroswarm.fire.engine import MAX_DROPS, drops_needed
from pyroswarm.fire.landscape import bundled_instance_dir

HOURS = "2"
BOM = b"\xef\xbb\xbf"


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def simulate(folder: Path, out: Path, *extra: str, ignition: str | None = "95") -> list[str]:
    argv = ["simulate", "--instance", str(folder), "--hours", HOURS, "--out", str(out), *extra]
    return argv + (["--ignition", ignition] if ignition else [])


def grids(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted((out / "Grids").rglob("*.csv"))}


def scenario_values() -> tuple[dict, list[dict]]:
    """forest20-a as {section: {key: value}} and its bases, on the bundled Sub20x20."""
    values = load_scenario("forest20-a").values()
    bases = values["fleet"].pop("bases")
    values["landscape"] = {"instance": "Sub20x20"}
    return values, bases


def write_scenario(path: Path, values: dict, bases: list[dict]) -> Path:
    path.write_text(toml_text(values, bases, "a probe"))
    return path


# -- special files: pipes, devices, folders ------------------------------------------------------


def run_child(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """The command in a child process: a read that blocks raises TimeoutExpired (the child killed)."""
    return subprocess.run(
        [sys.executable, "-m", "pyroswarm", *argv], cwd=cwd, capture_output=True, text=True, timeout=60
    )


def _instance(tmp: Path, drop: tuple[str, ...] = ()) -> Path:
    dst = tmp / "Sub20x20"
    shutil.copytree(bundled_instance_dir("Sub20x20"), dst)
    for f in drop:
        (dst / f).unlink()
    return dst


def _replace(target: Path, kind: str) -> None:
    """Put a named pipe, /dev/zero (a symlink to it) or a folder where a file was."""
    if target.exists() or target.is_symlink():
        target.unlink()
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "zero":
        target.symlink_to("/dev/zero")
    else:
        target.mkdir()


def _instance_file(name: str, drop: tuple[str, ...] = (), ignition: str | None = "95"):
    """A probe that replaces one file of an instance copy; the command is simulate."""

    def make(tmp: Path, kind: str) -> tuple[list[str], Path, str]:
        folder = _instance(tmp, drop)
        _replace(folder / name, kind)
        return simulate(folder, tmp / "out", ignition=ignition), tmp / "out", name

    return make


def _runs_file(tmp: Path, kind: str):
    _replace(tmp / "runs.csv", kind)
    return (
        simulate(Path("Sub20x20"), tmp / "out", "--runs", str(tmp / "runs.csv"), ignition=None),
        tmp / "out",
        "runs.csv",
    )


def _runs_weather(tmp: Path, kind: str):
    """A run list naming a weather file that is the fault."""
    folder = _instance(tmp)
    _replace(folder / "Weathers" / "Weather1.csv", kind)
    (tmp / "runs.csv").write_text("ignition,weather\n95,Weathers/Weather1.csv\n")
    return simulate(folder, tmp / "out", "--runs", str(tmp / "runs.csv"), ignition=None), tmp / "out", "Weather1.csv"


def _weather_option(tmp: Path, kind: str):
    _replace(tmp / "w.csv", kind)
    return simulate(Path("Sub20x20"), tmp / "out", "--weather", str(tmp / "w.csv")), tmp / "out", "w.csv"


def _scenario_file(tmp: Path, kind: str):
    _replace(tmp / "s.toml", kind)
    return (
        ["run", "--scenario", str(tmp / "s.toml"), "--planner", "greedy", "--out", str(tmp / "out")],
        tmp / "out",
        "s.toml",
    )


def _scenario_weather(tmp: Path, kind: str):
    values, bases = scenario_values()
    _replace(tmp / "w.csv", kind)
    values["weather"] = {"file": str(tmp / "w.csv")}
    path = write_scenario(tmp / "s.toml", values, bases)
    return ["run", "--scenario", str(path), "--planner", "greedy", "--out", str(tmp / "out")], tmp / "out", "w.csv"


def _dataset_file(tmp: Path, kind: str):
    _replace(tmp / "d.npz", kind)
    return ["train", "--model", "s", "--data", str(tmp / "d.npz"), "--out", str(tmp / "m.pt")], tmp / "m.pt", "d.npz"


def _model_file(tmp: Path, kind: str):
    pytest.importorskip("torch")
    _replace(tmp / "m.pt", kind)
    return ["evaluate", "--model", str(tmp / "m.pt"), "--data", str(tmp / "d.npz")], tmp / "none", "m.pt"


SPECIAL_TARGETS = {
    "Forest.asc": _instance_file("Forest.asc"),
    "Forest.prj": _instance_file("Forest.prj"),  # read for the map's coordinate system
    "Forest.tif": _instance_file("Forest.tif", drop=("Forest.asc",)),  # GeoTIFF: checked before GDAL opens it
    "fbp_lookup_table.csv": _instance_file("fbp_lookup_table.csv"),
    "Data.csv": _instance_file("Data.csv"),
    "Weather.csv": _instance_file("Weather.csv"),
    "Ignitions.csv": _instance_file("Ignitions.csv", ignition=None),
    "IgnitionPoints.csv": _instance_file("IgnitionPoints.csv", drop=("Ignitions.csv",), ignition=None),
    "elevation.asc": _instance_file("elevation.asc", drop=("Data.csv",)),
    "slope.asc": _instance_file("slope.asc", drop=("Data.csv",)),
    "saz.asc": _instance_file("saz.asc", drop=("Data.csv",)),
    "runs.csv": _runs_file,
    "runs-weather": _runs_weather,
    "--weather": _weather_option,
    "scenario": _scenario_file,
    "scenario-weather.file": _scenario_weather,
    "dataset": _dataset_file,
    "model": _model_file,
}
FOUND = {"fifo": "found a named pipe (FIFO)", "zero": "found a device", "folder": "found a folder"}


@pytest.mark.parametrize("kind", list(FOUND))
@pytest.mark.parametrize("target", list(SPECIAL_TARGETS))
def test_pipes_devices_and_folders_are_refused_without_opening_them(target, kind, tmp_path):
    argv, out, named = SPECIAL_TARGETS[target](tmp_path, kind)
    proc = run_child(argv, tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert named in line and FOUND[kind] in line, line
    assert not out.exists()


def test_a_file_past_its_size_limit_is_refused_naming_the_limit(instance_copy, tmp_path, monkeypatch, capsys):
    """/dev/zero is refused as a device; a regular file that is too big by its limit (here made small)."""
    monkeypatch.setattr(io, "TABLE_BYTES", 100)
    folder = instance_copy("Sub20x20")
    assert main(simulate(folder, tmp_path / "out")) == 2
    line = one_line(capsys.readouterr().err)
    assert "fbp_lookup_table.csv" in line and "past the limit of 100 bytes" in line, line
    monkeypatch.setattr(io, "TABLE_BYTES", 256 << 20)
    monkeypatch.setattr(io, "GRID_BYTES", 1000)
    assert main(simulate(folder, tmp_path / "out")) == 2
    line = one_line(capsys.readouterr().err)
    assert "Forest.asc" in line and "past the limit of 1000 bytes" in line, line
    assert not (tmp_path / "out").exists()


def test_read_input_bytes_reads_a_file_that_grows_only_up_to_its_limit(tmp_path):
    p = tmp_path / "f.csv"
    p.write_bytes(b"x" * 50)
    assert io.read_input_bytes(p, "a table", 50) == b"x" * 50
    with pytest.raises(InputError, match="f.csv: a table is 50 bytes, past the limit of 49 bytes"):
        io.read_input_bytes(p, "a table", 49)
    with pytest.raises(InputError, match=r"nope.csv: cannot read a table \(No such file"):
        io.read_input_bytes(tmp_path / "nope.csv", "a table", 49)


def test_a_pipe_swapped_in_after_the_check_is_refused_on_its_descriptor(tmp_path, monkeypatch):
    """The path is checked by stat, then opened non-blocking and checked again: a file replaced by a
    pipe between the two (here: stat made to lie) neither blocks the open nor is read."""
    real = tmp_path / "real.csv"
    real.write_text("WS,WD,FFMC,BUI\n1,2,3,4\n")
    fifo = tmp_path / "w.csv"
    os.mkfifo(fifo)
    real_stat = os.stat
    monkeypatch.setattr(io.os, "stat", lambda p, *a, **k: real_stat(real) if Path(p) == fifo else real_stat(p, *a, **k))
    with pytest.raises(InputError, match=r"w.csv: expected a weather table \(a regular file\), found a named pipe"):
        io.read_weather_table(fifo)


def test_weather_built_in_code_is_checked_too():
    from pyroswarm.fire.weather import Weather, constant_weather

    with pytest.raises(InputError, match=r"row 2: WD must be in \[0, 360\], got 720"):
        Weather(np.ones(2), np.array([10.0, 720.0]), np.full(2, 90.0), np.full(2, 60.0), source="test")
    with pytest.raises(InputError, match="WD must be in"):
        constant_weather(10.0, float("nan"))
    assert constant_weather(10.0, 360.0).wd_deg[0] == 0.0 and constant_weather(10.0, -90.0).wd_deg[0] == 270.0


# -- byte order marks ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def clean_grids(tmp_path_factory):
    """name of an instance variant -> the Grids simulate writes on the untouched variant."""
    cache: dict = {}

    def get(drop: tuple[str, ...] = (), ignition: str | None = "95") -> dict[str, bytes]:
        key = (drop, ignition)
        if key not in cache:
            tmp = tmp_path_factory.mktemp("clean")
            folder = _instance(tmp, drop)
            assert main(simulate(folder, tmp / "out", ignition=ignition)) == 0
            cache[key] = grids(tmp / "out")
        return cache[key]

    return get


BOM_FILES = [
    pytest.param("Forest.asc", (), "95", id="Forest.asc"),
    pytest.param("fbp_lookup_table.csv", (), "95", id="fbp_lookup_table.csv"),
    pytest.param("Data.csv", (), "95", id="Data.csv"),
    pytest.param("Weather.csv", (), "95", id="Weather.csv"),
    pytest.param("Ignitions.csv", (), None, id="Ignitions.csv"),
    pytest.param("IgnitionPoints.csv", ("Ignitions.csv",), None, id="IgnitionPoints.csv"),
    pytest.param("elevation.asc", ("Data.csv",), "95", id="elevation.asc"),
    pytest.param("slope.asc", ("Data.csv",), "95", id="slope.asc"),
    pytest.param("saz.asc", ("Data.csv",), "95", id="saz.asc"),
]


@pytest.mark.parametrize(("name", "drop", "ignition"), BOM_FILES)
def test_a_byte_order_mark_is_accepted_in_every_instance_file(
    name, drop, ignition, instance_copy, tmp_path, capsys, clean_grids
):
    folder = instance_copy("Sub20x20", drop=drop)
    p = folder / name
    p.write_bytes(BOM + p.read_bytes())
    assert main(simulate(folder, tmp_path / "out", ignition=ignition)) == 0, capsys.readouterr().err
    assert grids(tmp_path / "out") == clean_grids(drop, ignition)


def test_a_byte_order_mark_is_accepted_in_runs_and_scenario_files(tmp_path, capsys, clean_grids):
    (tmp_path / "runs.csv").write_bytes(BOM + b"ignition,weather\n95,\n")
    assert (
        main(simulate(Path("Sub20x20"), tmp_path / "out", "--runs", str(tmp_path / "runs.csv"), ignition=None)) == 0
    ), capsys.readouterr().err
    assert grids(tmp_path / "out") == clean_grids()
    values, bases = scenario_values()
    path = write_scenario(tmp_path / "s.toml", values, bases)
    plain = load_scenario(path)
    path.write_bytes(BOM + path.read_bytes())
    assert load_scenario(path) == plain
    assert main(["plan", "--scenario", str(path), "--planner", "greedy", "--json"]) == 0, capsys.readouterr().err


def test_a_byte_order_mark_inside_a_file_is_still_an_error(instance_copy, tmp_path, capsys):
    """Only a leading mark is dropped: one inside the header is a header error."""
    folder = instance_copy("Sub20x20")
    p = folder / "Forest.asc"
    p.write_bytes(p.read_bytes().replace(b"nrows", BOM + b"nrows", 1))
    assert main(simulate(folder, tmp_path / "out")) == 2
    assert "Forest.asc" in one_line(capsys.readouterr().err)


# -- grid headers and bodies -----------------------------------------------------------------------


def _edit_header(text: str, key: str, value: str) -> str:
    lines = text.split("\n")
    for k, line in enumerate(lines):
        if line.split() and line.split()[0].lower() == key.lower():
            lines[k] = f"{line.split()[0]} {value}"
            return "\n".join(lines)
    raise AssertionError(key)


HEADERS = [
    ("ncols", "nan", "Forest.asc:1: header ncols must be a finite number, got 'nan'"),
    ("ncols", "inf", "Forest.asc:1: header ncols must be a finite number, got 'inf'"),
    ("nrows", "inf", "Forest.asc:2: header nrows must be a finite number, got 'inf'"),
    ("nrows", "-inf", "Forest.asc:2: header nrows must be a finite number"),
    ("xllcorner", "nan", "Forest.asc:3: header xllcorner must be a finite number"),
    ("yllcorner", "inf", "Forest.asc:4: header yllcorner must be a finite number"),
    ("cellsize", "nan", "Forest.asc:5: header cellsize must be a finite number"),
    ("cellsize", "inf", "Forest.asc:5: header cellsize must be a finite number"),
    ("cellsize", "0", "Forest.asc:5: cellsize must be positive and at most 100000"),
    ("cellsize", "-100", "Forest.asc:5: cellsize must be positive"),
    ("cellsize", "1e300", "Forest.asc:5: cellsize must be positive and at most 100000 (map units), got 1e+300"),
    ("NODATA_value", "nan", "Forest.asc:6: header NODATA_value must be a finite number"),
    ("ncols", "20.5", "Forest.asc:1: ncols must be a positive integer, got 20.5"),
    ("ncols", "0", "Forest.asc:1: ncols must be a positive integer, got 0"),
    ("nrows", "-20", "Forest.asc:2: nrows must be a positive integer, got -20"),
    ("nrows", "1e10", "Forest.asc: 1e+10 rows x 20 columns is 2e+11 cells, past the limit of 1e+09"),
    ("ncols", "1e300", "Forest.asc: 20 rows x 1e+300 columns is 2e+301 cells, past the limit of 1e+09"),
    ("ncols", "twenty", "Forest.asc:1: header ncols must be a number, got 'twenty'"),
]


@pytest.mark.parametrize(("key", "value", "fragment"), HEADERS, ids=[f"{k}={v}" for k, v, _ in HEADERS])
def test_every_grid_header_value_is_checked(key, value, fragment, instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    p = folder / "Forest.asc"
    p.write_text(_edit_header(p.read_text(), key, value))
    assert main(simulate(folder, tmp_path / "out")) == 2
    assert fragment in one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


def test_a_header_key_given_twice_is_an_error(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    p = folder / "Forest.asc"
    p.write_text(p.read_text().replace("nrows 20", "ncols 20", 1))
    assert main(simulate(folder, tmp_path / "out")) == 2
    assert "Forest.asc:2: header ncols is given twice (lines 1 and 2)" in one_line(capsys.readouterr().err)


BODY = [
    (grid, token)
    for grid in ("Forest.asc", "elevation.asc", "slope.asc", "saz.asc")
    for token in ("nan", "NaN", "inf", "-inf", "Infinity")
]


@pytest.mark.parametrize(("grid", "token"), BODY, ids=[f"{g}-{t}" for g, t in BODY])
def test_a_value_that_is_not_finite_in_a_grid_body_names_file_line_and_cell(
    grid, token, instance_copy, tmp_path, capsys
):
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    p = folder / grid
    lines = p.read_text().split("\n")
    parts = lines[9].split()  # line 10: grid row 3
    parts[4] = token
    lines[9] = " ".join(parts)
    p.write_text("\n".join(lines))
    assert main(simulate(folder, tmp_path / "out")) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{grid}: values must be finite numbers, got {float(token)} (first at row 3, col 4, line 10" in line, line
    assert not (tmp_path / "out").exists()


def _geotiff(asc: Path, tif: Path, data: np.ndarray, nodata: float | None, dtype: str = "float32") -> None:
    """`data` written as a single-band GeoTIFF with the georeference of the grid `asc`."""
    rasterio = pytest.importorskip("rasterio")
    from affine import Affine  # rasterio's own dependency

    g = io.read_ascii_grid(asc)
    rows, cols = data.shape
    transform = Affine(g.cellsize, 0.0, g.xll, 0.0, -g.cellsize, g.yll + rows * g.cellsize)
    with rasterio.open(
        tif, "w", driver="GTiff", height=rows, width=cols, count=1, dtype=dtype, transform=transform, nodata=nodata
    ) as dst:
        dst.write(data.astype(dtype), 1)


GEOTIFF = [
    pytest.param("Forest", np.nan, np.nan, None, id="Forest-nan-marked-nodata-nan"),
    pytest.param(
        "Forest",
        np.nan,
        -9999.0,
        "Forest.tif: values must be finite numbers, got nan (first at row 3, col 4",
        id="Forest-nan-nodata-9999",
    ),
    pytest.param("Forest", np.inf, np.nan, "Forest.tif: values must be finite numbers, got inf", id="Forest-inf"),
    pytest.param(
        "Forest", np.nan, None, "Forest.tif: values must be finite numbers, got nan", id="Forest-nan-no-nodata"
    ),
    pytest.param("elevation", np.nan, np.nan, None, id="elevation-nan-marked-nodata-nan"),
    pytest.param(
        "elevation",
        -np.inf,
        -9999.0,
        "elevation.tif: values must be finite numbers, got -inf",
        id="elevation-minus-inf",
    ),
    pytest.param("slope", np.nan, -9999.0, "slope.tif: values must be finite numbers, got nan", id="slope-nan"),
]


@pytest.mark.parametrize(("stem", "value", "nodata", "fragment"), GEOTIFF)
def test_geotiff_values_that_are_not_finite(stem, value, nodata, fragment, instance_copy, tmp_path, capsys):
    """A GeoTIFF's nan is a missing cell when the band's nodata is nan (as float rasters mark them), and
    reads like the .asc with that cell at its NODATA_value; any other non-finite value is an error."""
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    asc = folder / f"{stem}.asc"
    data = io.read_ascii_grid(asc).data.copy()
    marked = data.copy()
    marked[3, 4] = -9999.0  # the same cell as the .asc marks it
    data[3, 4] = value
    _geotiff(asc, folder / f"{stem}.tif", data, nodata)
    want = folder.parent / "asc"
    shutil.copytree(folder, want)
    (want / f"{stem}.tif").unlink()
    header = "\n".join(asc.read_text().split("\n")[:6])
    body = "\n".join(" ".join(f"{v:g}" for v in row) for row in marked)
    (want / f"{stem}.asc").write_text(f"{header}\n{body}\n")
    asc.unlink()
    code = main(simulate(folder, tmp_path / "out"))
    err = capsys.readouterr().err
    if fragment is None:
        assert code == 0, err
        assert main(simulate(want, tmp_path / "want")) == 0, capsys.readouterr().err
        assert grids(tmp_path / "out") == grids(tmp_path / "want")
    else:
        assert code == 2 and fragment in one_line(err), err
        assert not (tmp_path / "out").exists()


# -- integer codes and ids -------------------------------------------------------------------------


def _lookup_edit(text: str, line: int, cell: int, value: str) -> str:
    lines = text.split("\n")
    cells = lines[line - 1].split(",")
    cells[cell] = value
    lines[line - 1] = ",".join(cells)
    return "\n".join(lines)


CODES = [
    pytest.param(
        lambda t: _lookup_edit(t, 3, 0, "1"),
        "fbp_lookup_table.csv:3: grid_value 1 is given twice (lines 2 and 3)",
        id="lookup-duplicate",
    ),
    pytest.param(
        lambda t: t + "2,2,Boreal Spruce,C-3,1,1,1,1,1,1\n",
        "grid_value 2 is given twice (lines 3 and",
        id="lookup-duplicate-last",
    ),
    pytest.param(
        lambda t: _lookup_edit(t, 3, 0, "2.9"),
        "fbp_lookup_table.csv:3: grid_value must be an integer fuel code, got '2.9'",
        id="lookup-2.9",
    ),
    pytest.param(
        lambda t: _lookup_edit(t, 3, 0, "nan"), "grid_value must be an integer fuel code, got 'nan'", id="lookup-nan"
    ),
    pytest.param(
        lambda t: _lookup_edit(t, 3, 0, "inf"), "grid_value must be an integer fuel code, got 'inf'", id="lookup-inf"
    ),
    pytest.param(
        lambda t: _lookup_edit(t, 3, 0, ""), "grid_value must be an integer fuel code, got ''", id="lookup-empty"
    ),
    pytest.param(
        lambda t: _lookup_edit(t, 3, 0, "two"), "grid_value must be an integer fuel code, got 'two'", id="lookup-text"
    ),
]


@pytest.mark.parametrize(("edit", "fragment"), CODES)
def test_fuel_lookup_codes_are_integers_given_once(edit, fragment, instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    p = folder / "fbp_lookup_table.csv"
    p.write_text(edit(p.read_text()))
    assert main(simulate(folder, tmp_path / "out")) == 2
    assert fragment in one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


IDS = [
    pytest.param(
        "Ignitions.csv", "1,95.7\n", "Ignitions.csv:2: Ncell must be an integer cell id, got '95.7'", id="Ncell-95.7"
    ),
    pytest.param(
        "Ignitions.csv", "1,nan\n", "Ignitions.csv:2: Ncell must be an integer cell id, got 'nan'", id="Ncell-nan"
    ),
    pytest.param(
        "Ignitions.csv", "1,\n", "Ignitions.csv:2: Ncell must be an integer cell id, got ''", id="Ncell-empty"
    ),
    pytest.param(
        "Ignitions.csv", "1,1e400\n", "Ignitions.csv:2: Ncell must be an integer cell id, got '1e400'", id="Ncell-inf"
    ),
]


@pytest.mark.parametrize(("name", "row", "fragment"), IDS)
def test_ignition_ids_are_integers(name, row, fragment, instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    (folder / name).write_text("Year,Ncell\n" + row)
    assert main(simulate(folder, tmp_path / "out", ignition=None)) == 2
    assert fragment in one_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("cell", "ok"), [("95.7", False), ("95.5", False), ("1e1000", False), ("95.0", True), ("95", True), (" 95 ", True)]
)
def test_run_list_ignitions_are_integers(cell, ok, tmp_path, capsys, clean_grids):
    (tmp_path / "runs.csv").write_text(f"ignition,weather\n{cell},\n")
    code = main(simulate(Path("Sub20x20"), tmp_path / "out", "--runs", str(tmp_path / "runs.csv"), ignition=None))
    err = capsys.readouterr().err
    if ok:
        assert code == 0, err
        assert grids(tmp_path / "out") == clean_grids()
    else:
        assert code == 2 and f"runs.csv:2: ignition must be an integer cell id, got '{cell}'" in one_line(err)


def test_a_float_code_that_is_an_integer_is_read_as_one(instance_copy, tmp_path, capsys, clean_grids):
    folder = instance_copy("Sub20x20")
    p = folder / "fbp_lookup_table.csv"
    p.write_text(_lookup_edit(p.read_text(), 3, 0, "2.0"))
    assert main(simulate(folder, tmp_path / "out")) == 0, capsys.readouterr().err
    assert grids(tmp_path / "out") == clean_grids()


@pytest.mark.parametrize("cells", ["[95.7]", "[95.0]", "[true]", '["95"]'])
def test_scenario_ignition_cells_are_toml_integers(cells, tmp_path, capsys):
    values, bases = scenario_values()
    path = write_scenario(tmp_path / "s.toml", values, bases)
    text = path.read_text().replace("cells = [95]", f"cells = {cells}")
    assert text != path.read_text()
    path.write_text(text)
    assert main(["plan", "--scenario", str(path), "--planner", "greedy"]) == 2
    assert f"{path}: ignition.cells: expected integer cell ids" in one_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("2", 2),
        ("2.0", 2),
        (" -3 ", -3),
        ("1e3", 1000),
        ("2.9", None),
        ("nan", None),
        ("inf", None),
        ("", None),
        ("x", None),
        ("0x10", None),
        ("1e300", None),
        (str(2**64), None),
        (str(2**63 - 1), 2**63 - 1),
    ],
)
def test_parse_integer(text, want):
    assert io.parse_integer(text) == want


# -- weather ranges --------------------------------------------------------------------------------

WEATHER = [
    (col, v)
    for col, values in (
        ("WD", ("720", "-1", "360.5", "-0.001")),
        ("WS", ("-1", "300.5", "1e9")),
        ("FFMC", ("101.5", "-1")),
        ("BUI", ("-0.5", "1001")),
    )
    for v in values
]


@pytest.mark.parametrize(("col", "value"), WEATHER, ids=[f"{c}={v}" for c, v in WEATHER])
def test_weather_values_out_of_range_name_file_line_and_value(col, value, instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    p = folder / "Weather.csv"
    lines = p.read_text().split("\n")
    header = lines[0].split(",")
    cells = lines[2].split(",")
    cells[header.index(col)] = value
    lines[2] = ",".join(cells)
    p.write_text("\n".join(lines))
    assert main(simulate(folder, tmp_path / "out")) == 2
    line = one_line(capsys.readouterr().err)
    assert f"Weather.csv:3: column {col} must be in [" in line and f"got '{value}'" in line, line
    assert not (tmp_path / "out").exists()


def test_weather_at_the_ends_of_its_ranges_is_accepted(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    (folder / "Weather.csv").write_text("WS,WD,FFMC,BUI\n0,360,101,1000\n300,0,0,0\n")
    assert main(simulate(folder, tmp_path / "out")) == 0, capsys.readouterr().err


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("wd_deg", 720.0),
        ("wd_deg", -1.0),
        ("ws_kmh", -1.0),
        ("ws_kmh", 301.0),
        ("ffmc", 102.0),
        ("bui", -1.0),
        ("bui", 1001.0),
    ],
)
def test_constant_weather_keys_out_of_range(key, value, tmp_path, capsys):
    values, bases = scenario_values()
    values["weather"][key] = value
    path = write_scenario(tmp_path / "s.toml", values, bases)
    assert main(["plan", "--scenario", str(path), "--planner", "greedy"]) == 2
    assert f"{path}: weather.{key}: expected a number in [" in one_line(capsys.readouterr().err)


def test_a_scenario_weather_file_out_of_range_names_the_file_and_line(tmp_path, capsys):
    (tmp_path / "w.csv").write_text("WS,WD,FFMC,BUI\n20,90,90,60\n20,720,90,60\n")
    values, bases = scenario_values()
    values["weather"] = {"file": str(tmp_path / "w.csv")}
    path = write_scenario(tmp_path / "s.toml", values, bases)
    assert main(["run", "--scenario", str(path), "--planner", "greedy", "--out", str(tmp_path / "out")]) == 2
    assert "w.csv:3: column WD must be in [0, 360]" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


# -- TOML nesting ----------------------------------------------------------------------------------

DEEP = [
    pytest.param("a = " + "[" * 20000 + "]" * 20000 + "\n", id="arrays-20000"),
    pytest.param("a = " + "[" * 2000 + "]" * 2000 + "\n", id="arrays-2000"),
    pytest.param("a = " + "{b = " * 5000 + "1" + "}" * 5000 + "\n", id="inline-tables-5000"),
    pytest.param("a = " + "[{b = " * 3000 + "1" + "}]" * 3000 + "\n", id="mixed-3000"),
]


@pytest.mark.parametrize("text", DEEP)
def test_toml_nested_past_the_parser_is_one_line(text, tmp_path, capsys):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    assert main(["run", "--scenario", str(path), "--planner", "greedy", "--out", str(tmp_path / "out")]) == 2
    assert f"{path}: arrays or inline tables nested too deeply" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


# -- control characters in names -------------------------------------------------------------------


def _set_string(text: str, old: str, new_escaped: str) -> str:
    assert old in text, old
    return text.replace(old, new_escaped, 1)


NAMES = [
    pytest.param('name = "forest20-a"', 'name = "forest20-a\\n"', "name:", id="name-trailing-newline"),
    pytest.param('name = "forest20-a"', 'name = "forest\\u001b20"', "name:", id="name-escape"),
    pytest.param('name = "NW"', 'name = "N\\nW"', "fleet.bases[0].name: expected printable text", id="base-newline"),
    pytest.param('name = "NW"', 'name = "N\\tW"', "fleet.bases[0].name: expected printable text", id="base-tab"),
    pytest.param('name = "NW"', 'name = "N\\rW"', "fleet.bases[0].name: expected printable text", id="base-cr"),
    pytest.param('name = "NW"', 'name = "N\\u0000W"', "fleet.bases[0].name: expected printable text", id="base-nul"),
    pytest.param('name = "NW"', 'name = "N\\u007fW"', "fleet.bases[0].name: expected printable text", id="base-del"),
    pytest.param('name = "NW"', 'name = "N\\u001bW"', "fleet.bases[0].name: expected printable text", id="base-esc"),
    pytest.param(
        'name = "NW"', 'name = "N\\u200bW"', "fleet.bases[0].name: expected printable text", id="base-zero-width-space"
    ),
    pytest.param(
        'name = "NW"', 'name = "N\\u2028W"', "fleet.bases[0].name: expected printable text", id="base-line-separator"
    ),
    pytest.param(
        'name = "NW"', 'name = "N\\u0085W"', "fleet.bases[0].name: expected printable text", id="base-next-line"
    ),
    pytest.param(
        'instance = "Sub20x20"',
        'instance = "Sub20x20\\n"',
        "landscape.instance: expected printable text",
        id="instance-newline",
    ),
    pytest.param(
        'lookahead = "mission"',
        'lookahead = "mission\\u0007"',
        "objective.lookahead: expected printable",
        id="lookahead-bell",
    ),
    pytest.param("[safety]", '[safety]\n"risk\\nx" = 1', "unknown key safety.'risk\\nx'", id="key-newline"),
]


@pytest.mark.parametrize(("old", "new", "fragment"), NAMES)
def test_names_with_control_characters_are_refused(old, new, fragment, tmp_path, capsys):
    values, bases = scenario_values()
    path = write_scenario(tmp_path / "s.toml", values, bases)
    path.write_text(_set_string(path.read_text(), old, new))
    assert main(["run", "--scenario", str(path), "--planner", "greedy", "--out", str(tmp_path / "out")]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{path}: {fragment}" in line, line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("key", ["weather.file", "landscape.fuel_types"])
def test_control_characters_in_paths_and_lists(key, tmp_path, capsys):
    values, bases = scenario_values()
    if key == "weather.file":
        values["weather"] = {"file": "Weathers/Weather1.csv"}
        old, new = '"Weathers/Weather1.csv"', '"Weathers/Weather1.csv\\u0000"'
    else:
        values["landscape"] = {"generator": "patchy", "fuel_types": ["C-2"]}
        old, new = '["C-2"]', '["C-2\\n"]'
    path = write_scenario(tmp_path / "s.toml", values, bases)
    path.write_text(_set_string(path.read_text(), old, new))
    assert main(["plan", "--scenario", str(path), "--planner", "greedy"]) == 2
    assert f"{path}: {key}: expected printable text" in one_line(capsys.readouterr().err)


def test_a_printable_base_name_round_trips_through_the_run_folder(tmp_path, capsys):
    """Printable text that is not ASCII is a name like any other: the run's scenario.toml loads back."""
    values, bases = scenario_values()
    bases[0]["name"] = 'Nörd "Ost" \\ 北'
    values[""]["horizon_slots"] = 1
    path = write_scenario(tmp_path / "s.toml", values, bases)
    assert main(["run", "--scenario", str(path), "--planner", "greedy", "--out", str(tmp_path / "out")]) == 0, (
        capsys.readouterr().err
    )
    back = load_scenario(tmp_path / "out" / "scenario.toml")
    assert back.bases[0].name == bases[0]["name"] and back.bases == load_scenario(path).bases


# -- drop counts and the solver's input ------------------------------------------------------------

HFI = np.array([0.0, 1.0, 3999.0, 4000.0, 4001.0, 1e5, 1e300, np.inf, np.nan])


@pytest.mark.parametrize("kw", [5e-324, 1e-300, 1e-12, 1e-3, 1.0, 4000.0, 1e300])
def test_drops_needed_never_wraps(kw):
    need = drops_needed(HFI, kw)
    assert need.dtype == np.int32 and need.shape == HFI.shape
    assert (need >= 1).all() and (need <= MAX_DROPS).all()
    with np.errstate(all="ignore"):
        exact = np.ceil(HFI / kw)
    small = np.isfinite(exact) & (exact <= MAX_DROPS)
    assert np.array_equal(need[small], np.maximum(1, exact[small]).astype(np.int32))
    assert (need[~small] == MAX_DROPS).all()  # a count past the cap (or nan) is the cap, never less
    assert np.all(np.diff(need[:-1]) >= 0)  # more intensity never needs fewer drops


def test_a_tiny_drop_leaves_a_fire_burning_under_planner_none():
    """With drops that handle 1e-300 kW/m every burning cell needs the cap: `none` puts nothing out
    (a wrapped count of -2**31 would have counted every cell as quenched)."""
    from pyroswarm.mission.env import MissionEnv
    from pyroswarm.mission.episode import run_episode

    scn = load_scenario("forest20-a")
    scn = replace(
        scn, drops=replace(scn.drops, intensity_kw_per_m_per_drop=1e-300), general=replace(scn.general, horizon_slots=2)
    )
    ep = run_episode(MissionEnv(scn), "none", 0)
    assert not ep.summary["extinguished"] and ep.summary["burned_cells"] > 0


SCIP_KEYS = [
    ("safety", "risk", 5e-324),
    ("safety", "risk", 1e-7),
    ("safety", "risk", 0.6),
    ("safety", "risk", 0.0),
    ("fleet", "speed_m_per_min", 1e-300),
    ("fleet", "speed_m_per_min", 0.5),
    ("fleet", "battery_range_m", 1e-300),
    ("landscape", "cell_size_m", 1e-300),
    ("drops", "intensity_kw_per_m_per_drop", 1e-300),
    ("drops", "intensity_kw_per_m_per_drop", 0.5),
    ("objective", "burn", 1e9),
    ("objective", "holdover", 1e7),
    ("objective", "move", 1001.0),
    ("objective", "base", 1e9),
]


@pytest.mark.parametrize(("section", "key", "value"), SCIP_KEYS, ids=[f"{s}.{k}={v!r}" for s, k, v in SCIP_KEYS])
def test_values_that_trap_the_solver_are_refused_at_load(section, key, value, tmp_path, capsys):
    values, bases = scenario_values()
    if section == "landscape":
        values["landscape"] = {"generator": "patchy", "rows": 20, "cols": 20}
    values[section][key] = value
    path = write_scenario(tmp_path / "s.toml", values, bases)
    assert main(["plan", "--scenario", str(path), "--planner", "mip-ccro", "--out", str(tmp_path / "p.json")]) == 2
    assert f"{path}: {section}.{key}: expected a number in " in one_line(capsys.readouterr().err)
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize(
    ("section", "key", "value", "named"),
    [
        ("safety", "risk", 5e-324, "safety.risk"),
        ("fleet", "speed_m_per_min", 1e-300, "fleet.speed_m_per_min"),
        ("delivery", "mean_minutes", np.inf, "delivery.mean_minutes"),
    ],
)
@pytest.mark.parametrize("planner", ["mip-ccro", "mip", "benders"])
def test_a_slot_the_solver_would_refuse_names_the_key(section, key, value, named, planner):
    """Past the scenario's checks (a Scenario built in code): the slot's numbers are checked before SCIP."""
    from pyroswarm.mission.world import build_world, default_surrogate, ignite, slot_instance
    from pyroswarm.plan.planners import get_planner, solve

    scn = load_scenario("forest20-a")
    scn = replace(scn, **{("general" if not section else section): replace(scn.section(section), **{key: value})})
    if section == "delivery":
        from pyroswarm.plan.instance import DeliveryModel

        world = build_world(load_scenario("forest20-a"))
        n = len(world.drone_base)
        inst = slot_instance(world, ignite(world, 0), np.ones(n), np.ones(n, dtype=bool), default_surrogate())
        mu, sigma = DeliveryModel().moments(inst.cell_xy)
        inst = replace(inst, mu=mu * value)
    else:
        world = build_world(scn)
        n = len(world.drone_base)
        inst = slot_instance(world, ignite(world, 0), np.ones(n), np.ones(n, dtype=bool), default_surrogate())
    with pytest.raises(InputError, match=rf"^{named}: .* past the 1e\+12 the solver takes"):
        solve(inst, get_planner(planner), time_limit=5.0, gap=1e-3, seed=0)


def test_an_error_scip_raises_is_one_line_exit_3(tmp_path, monkeypatch, capsys):
    import pyroswarm.plan.scip as scip

    def refuse(model):
        raise Exception("SCIP: error in input data!")

    monkeypatch.setattr(scip, "optimize", refuse)
    out = tmp_path / "p.json"
    assert main(["plan", "--scenario", "forest20-a", "--planner", "mip", "--out", str(out)]) == 3
    line = one_line(capsys.readouterr().err)
    assert "planner mip: the slot of" in line and "SCIP: error in input data!" in line, line
    assert not out.exists()
    with pytest.raises(ValueError, match="not SCIP's"):  # other exceptions pass unchanged
        with scip.scip_errors("x"):
            raise ValueError("not SCIP's")
    with pytest.raises(SolverError, match="^x: SCIP: error in LP solver!"):
        with scip.scip_errors("x"):
            raise Exception("SCIP: error in LP solver!")


@pytest.mark.parametrize("planner", ["benders", "mip-ccro"])
def test_delivery_without_spread_plans(planner, tmp_path, capsys):
    """delivery.cv = 0 (no spread in delivery times) is in range: the cone's tangent is 0, not 0 / 0."""
    values, bases = scenario_values()
    values["delivery"]["cv"] = 0.0
    path = write_scenario(tmp_path / "s.toml", values, bases)
    assert main(["plan", "--scenario", str(path), "--planner", planner, "--json"]) == 0, capsys.readouterr().err


# -- bench seeds and names -------------------------------------------------------------------------

BENCH = [
    pytest.param(["--planners", "greedy,greedy"], "--planners: greedy given more than once", id="planner-twice"),
    pytest.param(
        ["--scenarios", "forest20-a,forest20-a"], "--scenarios: forest20-a given more than once", id="scenario-twice"
    ),
    pytest.param(
        ["--seed", str(2**32 - 10), "--seeds", "11"],
        f"runs seeds up to {2**32}, past the largest seed",
        id="seeds-past-32-bits",
    ),
    pytest.param(["--seed", str(2**32 - 1), "--seeds", "2"], "past the largest seed", id="last-seed-plus-one"),
]


@pytest.mark.parametrize(("argv", "fragment"), BENCH)
def test_bench_names_once_and_seeds_within_32_bits(argv, fragment, tmp_path, capsys):
    out = tmp_path / "bench"
    options = {"--scenarios": "forest20-a", "--planners": "none", "--seeds": "1"}
    options.update(dict(zip(argv[::2], argv[1::2], strict=True)))
    assert main(["bench", *[x for kv in options.items() for x in kv], "--workers", "1", "--out", str(out)]) == 2
    assert fragment in one_line(capsys.readouterr().err)
    assert not out.exists()


def test_the_last_32_bit_seed_is_a_bench_seed(tmp_path, capsys):
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-a",
                "--planners",
                "none",
                "--seed",
                str(2**32 - 1),
                "--seeds",
                "1",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    ), capsys.readouterr().err
    assert str(2**32 - 1) in (out / "episodes.csv").read_text()


def test_a_fuel_code_past_64_bits_is_a_short_error(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    lines = (folder / "Forest.asc").read_text().splitlines()
    parts = lines[7].split()
    parts[2] = "1e300"
    lines[7] = " ".join(parts)
    (folder / "Forest.asc").write_text("\n".join(lines) + "\n")
    assert main(simulate(folder, tmp_path / "out")) == 2
    line = one_line(capsys.readouterr().err)
    assert "fuel code 1e+300" in line and len(line) < 300, line
