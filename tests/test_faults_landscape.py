"""Instance folders with one thing wrong (or unusual): a Data.csv value out of range or not finite, a
terrain grid of another shape or with nan, grids Cell2Fire does not read, mixedwood shares. A bad
folder is one stderr line naming the file, exit 2, no traceback and no output; an unusual one loads
as the Cell2Fire binary would read it, and a grid it does not read is named on stderr."""

from __future__ import annotations

import re

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.errors import InputError
from pyroswarm.fire import io
from pyroswarm.fire.landscape import DATA_RANGES, load_instance

CELL = 95  # a burnable C-3 cell of Sub20x20 (slope 9 %, azimuth 103), its Data.csv row is line 96
ROW, COL = divmod(CELL - 1, 20)
NONFUEL_CELL = 4  # a non-fuel cell of Sub20x20


def _simulate(folder, tmp_path, capsys, ignition=CELL):
    out = tmp_path / "out"
    code = main(["simulate", "--instance", str(folder), "--hours", "2", "--ignition", str(ignition), "--out", str(out)])
    return code, capsys.readouterr().err, out


def _assert_one_line_error(code, err, out, *fragments):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    assert not out.exists()


def _set_field(folder, cell, key, text):
    """Data.csv's field `key` of a cell (1-based id) set to `text`."""
    path = folder / "Data.csv"
    lines = path.read_text().splitlines()
    j = lines[0].split(",").index(key)
    cells = lines[cell].split(",")
    cells[j] = text
    lines[cell] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def _set_grid_cell(path, row, col, text):
    lines = path.read_text().splitlines()
    body = [i for i, ln in enumerate(lines) if ln.split() and ln.split()[0].lower() not in io._HEADER_KEYS]
    vals = lines[body[row]].split()
    vals[col] = text
    lines[body[row]] = " ".join(vals)
    path.write_text("\n".join(lines) + "\n")


def _set_fuel_name(folder, grid_value, name):
    """The lookup table's fuel_type of one grid value."""
    path = folder / "fbp_lookup_table.csv"
    lines = path.read_text().splitlines()
    for i, ln in enumerate(lines):
        cells = ln.split(",")
        if cells[0] == str(grid_value):
            cells[3] = name
            lines[i] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


# -- Data.csv values: each column pyroswarm reads, not finite or out of its range -------------------------


def _value_probes():
    out = []
    for key, (lo, hi, _) in DATA_RANGES.items():
        for text in ("nan", "inf", "-inf", "NaN"):
            out.append(pytest.param(key, text, f"column {key} must be a finite number", id=f"{key}={text}"))
        low, high = lo - (1 if hi - lo < 50 else 5), hi + (1 if hi - lo < 50 else 5)
        for v in (low, high):
            out.append(pytest.param(key, f"{v:g}", f"column {key} must be in {lo:g}..{hi:g}", id=f"{key}={v:g}"))
    out.append(pytest.param("ps", "-80", "column ps must be in 0..10000 (slope, %), got -80", id="ps=-80"))
    out.append(pytest.param("cur", "250", "column cur must be in 0..100 (grass curing, %), got 250", id="cur=250"))
    out.append(pytest.param("lat", "999", "column lat must be in -90..90", id="lat=999"))
    out.append(pytest.param("ps", "abc", "column ps must be a number, got 'abc'", id="ps=abc"))
    # what pandas reads as missing: written out, a value that is not a number (an empty field is "not given")
    for text in ("NA", "null", "NULL", "None", "N/A", "n/a", "#N/A", "<NA>", "-nan", "-NaN", "1.#IND", "Infinity"):
        out.append(pytest.param("cur", text, "column cur must be a ", id=f"cur={text}"))
    return out


@pytest.fixture(params=["csv", "numpy", "pandas"])
def parser(request, monkeypatch):
    """Which of io's Data.csv readers runs: by file size normally; here forced on the small Sub20x20."""
    if request.param == "csv":
        monkeypatch.setattr(io, "FAST_CSV_BYTES", 1 << 40)
    else:
        monkeypatch.setattr(io, "FAST_CSV_BYTES", 0)
        monkeypatch.setattr(io, "PANDAS_CSV_BYTES", 0 if request.param == "pandas" else 1 << 40)
    return request.param


@pytest.mark.parametrize(("key", "text", "fragment"), _value_probes())
def test_bad_data_csv_value(instance_copy, tmp_path, capsys, parser, key, text, fragment):
    folder = instance_copy("Sub20x20")
    _set_field(folder, CELL, key, text)
    code, err, out = _simulate(folder, tmp_path, capsys)
    _assert_one_line_error(code, err, out, f"{folder / 'Data.csv'}:{CELL + 1}: ", fragment)


# -- terrain grids (read without Data.csv): another shape, nan/inf, out of range --------------------------

GRID_KEY = {"slope": "ps", "saz": "saz", "elevation": "elev"}


def _reshape_grid(path, rows, cols):
    """The grid cut (or its last row repeated) to rows x cols, with its header to match."""
    g = io.read_ascii_grid(path)
    data = np.vstack([g.data] + [g.data[-1:]] * max(0, rows - g.data.shape[0]))[:rows, :cols]
    head = (
        f"ncols {cols}\nnrows {rows}\nxllcorner {g.xll}\nyllcorner {g.yll}\ncellsize {g.cellsize}\nNODATA_value -9999\n"
    )
    path.write_text(head + "\n".join(" ".join(f"{v:g}" for v in r) for r in data) + "\n")


@pytest.mark.parametrize("stem", ["elevation", "slope", "saz"])
@pytest.mark.parametrize(("rows", "cols"), [(10, 10), (20, 19), (21, 20)])
def test_terrain_grid_of_another_shape(instance_copy, tmp_path, capsys, stem, rows, cols):
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    _reshape_grid(folder / f"{stem}.asc", rows, cols)
    code, err, out = _simulate(folder, tmp_path, capsys)
    _assert_one_line_error(
        code, err, out, f"{folder / (stem + '.asc')}: grid is {rows}x{cols} (rows x cols), expected 20x20 as Forest.asc"
    )


@pytest.mark.parametrize("stem", ["elevation", "slope", "saz"])
@pytest.mark.parametrize("text", ["nan", "inf", "-inf"])
def test_terrain_grid_value_not_finite(instance_copy, tmp_path, capsys, stem, text):
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    _set_grid_cell(folder / f"{stem}.asc", ROW, COL, text)
    code, err, out = _simulate(folder, tmp_path, capsys)
    _assert_one_line_error(
        code, err, out, f"{folder / (stem + '.asc')}: values must be finite numbers", f"row {ROW}, col {COL}"
    )


@pytest.mark.parametrize(
    ("stem", "text"),
    [
        ("slope", "-80"),
        ("slope", "20000"),
        ("saz", "400"),
        ("saz", "-1"),
        ("elevation", "20000"),
        ("elevation", "-600"),
    ],
)
def test_terrain_grid_value_out_of_range(instance_copy, tmp_path, capsys, stem, text):
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    _set_grid_cell(folder / f"{stem}.asc", ROW, COL, text)
    lo, hi, _ = DATA_RANGES[GRID_KEY[stem]]
    code, err, out = _simulate(folder, tmp_path, capsys)
    _assert_one_line_error(
        code,
        err,
        out,
        f"{folder / (stem + '.asc')}: values must be in {lo:g}..{hi:g}",
        f"got {text} at row {ROW}, col {COL}",
    )


def test_grid_shape_does_not_matter_where_data_csv_gives_the_column(instance_copy):
    """Sub40x40's slope.asc and saz.asc are 20x20, but its Data.csv has ps and saz: they are not read."""
    folder = instance_copy("Sub40x40")
    assert load_instance(folder).slope_pct[:400].any()


# -- NODATA ----------------------------------------------------------------------------------------------


def test_ignition_on_a_nodata_cell_says_nodata(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    _set_grid_cell(folder / "Forest.asc", ROW, COL, "-9999")
    code, err, out = _simulate(folder, tmp_path, capsys)
    _assert_one_line_error(code, err, out, f"cell {CELL} (row {ROW}, col {COL})", "is NODATA")
    assert "non-fuel" not in err


def test_ignition_on_a_nonfuel_cell_says_nonfuel(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    code, err, out = _simulate(folder, tmp_path, capsys, ignition=NONFUEL_CELL)
    _assert_one_line_error(code, err, out, f"cell {NONFUEL_CELL}", "is non-fuel (NF)")


# -- values outside the ranges that Cell2Fire's own instances hold, accepted ------------------------------


@pytest.mark.parametrize(
    ("cell", "fields", "check"),
    [
        pytest.param(CELL, {"ps": "0", "saz": "-1"}, lambda lsc: lsc.aspect_deg[CELL - 1] == -1, id="flat-saz=-1"),
        pytest.param(CELL, {"ps": "0", "saz": "65535"}, lambda lsc: lsc.slope_pct[CELL - 1] == 0, id="flat-saz=65535"),
        pytest.param(
            NONFUEL_CELL,
            {"ps": "-9999", "saz": "-9999", "elev": "-9999"},
            lambda lsc: not lsc.burnable[NONFUEL_CELL - 1],
            id="nonfuel-cell-nodata-values",
        ),
        pytest.param(
            CELL,
            {"ps": "12.7", "saz": "359.9"},
            lambda lsc: (lsc.slope_pct[CELL - 1], lsc.aspect_deg[CELL - 1]) == (12, 359),
            id="integer-part",
        ),
        pytest.param(
            CELL,
            {"cur": "", "gfl": "", "pc": "", "pdf": ""},
            lambda lsc: (lsc.curing_pct[CELL - 1], lsc.gfl_kg_m2[CELL - 1]) == (60, 0.35),
            id="blanks-default",
        ),
        pytest.param(
            CELL,
            {"ps": "10000", "saz": "360", "cur": "100", "pc": "0"},
            lambda lsc: lsc.slope_pct[CELL - 1] == 10000,
            id="range-ends",
        ),
    ],
)
def test_unusual_values_that_load(instance_copy, cell, fields, check):
    folder = instance_copy("Sub20x20")
    for key, text in fields.items():
        _set_field(folder, cell, key, text)
    assert check(load_instance(folder))


def test_sloped_cell_needs_an_azimuth_in_range(instance_copy):
    folder = instance_copy("Sub20x20")
    _set_field(folder, CELL, "ps", "5")
    _set_field(folder, CELL, "saz", "-1")
    with pytest.raises(InputError, match=r"Data.csv:96: column saz must be in 0..360 .*where the slope is 0\), got -1"):
        load_instance(folder)


# -- grids Cell2Fire does not read: named on stderr, the run goes on --------------------------------------


@pytest.mark.parametrize(
    ("setup", "name", "fragment"),
    [
        pytest.param(
            lambda f: (f / "saz.asc").rename(f / "aspect.asc"),
            "aspect.asc",
            "reads the slope azimuth from saz.asc",
            id="aspect-only",
        ),
        pytest.param(
            lambda f: (f / "aspect.asc").write_bytes((f / "saz.asc").read_bytes()),
            "aspect.asc",
            "copy it to saz.asc",
            id="aspect-beside-saz",
        ),
        pytest.param(
            lambda f: (f / "cur.asc").write_bytes((f / "slope.asc").read_bytes()),
            "cur.asc",
            "Data.csv's cur column",
            id="cur",
        ),
        pytest.param(
            lambda f: (f / "curing.asc").write_bytes((f / "slope.asc").read_bytes()),
            "curing.asc",
            "Data.csv's cur column",
            id="curing",
        ),
        pytest.param(
            lambda f: (f / "cbh.asc").write_bytes((f / "slope.asc").read_bytes()),
            "cbh.asc",
            "not a grid Cell2Fire reads",
            id="unknown-asc",
        ),
        pytest.param(
            lambda f: (f / "fuel_moisture.tif").write_bytes(b"II*\x00"),
            "fuel_moisture.tif",
            "not a grid Cell2Fire reads",
            id="unknown-tif",
        ),
        pytest.param(
            lambda f: (f / "Forest.tif").write_bytes(b"II*\x00"),
            "Forest.tif",
            "Forest.asc is read instead",
            id="tif-beside-asc",
        ),
        pytest.param(
            lambda f: (f / "slope_missing.asc").write_bytes((f / "slope.asc").read_bytes()),
            "slope_missing.asc",
            "not a grid Cell2Fire reads",
            id="renamed-grid",
        ),
    ],
)
@pytest.mark.parametrize("data_csv", [True, False], ids=["with-data-csv", "grids-only"])
def test_grid_not_read_is_named(instance_copy, tmp_path, capsys, setup, name, fragment, data_csv):
    folder = instance_copy("Sub20x20", drop=() if data_csv else ("Data.csv",))
    setup(folder)
    code, err, out = _simulate(folder, tmp_path, capsys)
    assert code == 0, err
    warned = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert warned == [f"warning: {folder / name}: ignored; " + warned[0].split("; ", 1)[1]], err
    assert fragment in warned[0] and (out / "Grids").is_dir()


def test_aspect_asc_is_not_read_as_saz(instance_copy):
    """As Cell2Fire's data generator, which reads saz.asc only: aspect.asc alone gives no azimuth."""
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    (folder / "saz.asc").rename(folder / "aspect.asc")
    lsc = load_instance(folder)
    assert not lsc.aspect_deg.any() and lsc.slope_pct.any()


def test_cur_asc_is_not_read(instance_copy):
    """Cell2Fire's data generator drops cur.asc's values: grass keeps Data.csv's (or the default) curing."""
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    (folder / "cur.asc").write_text((folder / "slope.asc").read_text())
    assert set(load_instance(folder).curing_pct) == {60.0}


def test_grids_a_folder_reads_are_not_named(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")  # Data.csv gives what its elevation, slope and saz grids hold
    code, err, _ = _simulate(folder, tmp_path, capsys)
    assert code == 0 and "warning" not in err, err


# -- mixedwood: percent conifer / dead fir ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "fields", "fuel", "pc", "pdf"),
    [
        pytest.param("M-1", {}, 10, 0, 0, id="M-1"),
        pytest.param("M-2", {}, 11, 0, 0, id="M-2"),
        pytest.param("M-1/M-2", {}, 10, 0, 0, id="M-1/M-2"),
        pytest.param("M-1 (25 PC)", {}, 10, 25, 0, id="M-1-25PC"),
        pytest.param("M-1/M-2 (40 PC)", {}, 10, 40, 0, id="M-1/M-2-40PC"),
        pytest.param("M-1", {"pc": "30"}, 10, 30, 0, id="M-1+data-pc"),
        pytest.param("M-1 (25 PC)", {"pc": "30"}, 10, 30, 0, id="data-pc-first"),
        pytest.param("M-1 (25 PC)", {"pc": ""}, 10, 25, 0, id="empty-pc-takes-name"),
        pytest.param("M-1", {"pc": "12.9"}, 10, 12, 0, id="pc-integer-part"),
        pytest.param("M-3", {}, 12, 0, 0, id="M-3"),
        pytest.param("M-3/M-4 (15 PDF)", {}, 12, 0, 15, id="M-3/M-4-15PDF"),
        pytest.param("M-4", {"pdf": "20"}, 13, 0, 20, id="M-4+data-pdf"),
        pytest.param("M-3 (05 PDF)", {"pdf": "60"}, 12, 0, 60, id="data-pdf-first"),
    ],
)
def test_mixedwood_shares(instance_copy, tmp_path, capsys, name, fields, fuel, pc, pdf):
    folder = instance_copy("Sub20x20")
    _set_fuel_name(folder, 3, name)  # cell 95 and every other C-3 cell
    for key, text in fields.items():
        _set_field(folder, CELL, key, text)
    lsc = load_instance(folder)
    grid3 = io.read_ascii_grid(folder / "Forest.asc").data.reshape(-1) == 3
    assert (lsc.fuel[CELL - 1], lsc.pc_pct[CELL - 1], lsc.pdf_pct[CELL - 1]) == (fuel, pc, pdf)
    others = grid3.copy()
    others[CELL - 1] = False
    name_pc = 25 if "25 PC" in name else 40 if "40 PC" in name else 0
    assert set(lsc.pc_pct[others]) == {name_pc}  # the cells whose Data.csv field is empty: the name's share
    code, err, _ = _simulate(folder, tmp_path, capsys)
    assert code == 0, err


def test_pc_changes_the_m1_spread(instance_copy):
    """The share read is the one the engine uses: more conifer, a faster M-1 fire."""
    from pyroswarm.fire import FireSimulator, constant_weather

    folder = instance_copy("Sub20x20")
    burned = []
    for name in ("M-1", "M-1 (80 PC)"):
        _set_fuel_name(folder, 3, name)
        lsc = load_instance(folder)
        burned.append(int(FireSimulator(lsc).run([CELL], constant_weather(20, 270), 6)[0, -1].sum()))
    assert burned[1] > burned[0]


@pytest.mark.parametrize(
    "name", ["pc_pct", "pdf_pct", "gfl_kg_m2", "curing_pct", "slope_pct", "aspect_deg", "elev_m", "value"]
)
def test_a_landscape_built_in_code_must_be_finite(name):
    from dataclasses import replace

    from pyroswarm.fire import homogeneous

    lsc = homogeneous(3, 4, "M-1 (50 PC)")
    bad = getattr(lsc, name).copy()
    bad[5] = np.nan
    with pytest.raises(InputError, match=re.escape(f"landscape {lsc.name}: {name} must be finite, got nan at cell 6")):
        replace(lsc, **{name: bad})


def _write_tif(path, data, nodata, like):
    """A single-band float GeoTIFF of `data` on the grid of the ESRI ASCII file `like`."""
    rasterio = pytest.importorskip("rasterio")
    from affine import Affine  # rasterio's own dependency

    g = io.read_ascii_grid(like)
    transform = Affine(g.cellsize, 0.0, g.xll, 0.0, -g.cellsize, g.yll + data.shape[0] * g.cellsize)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=data.shape[0],
        width=data.shape[1],
        count=1,
        dtype="float32",
        transform=transform,
        nodata=nodata,
    ) as dst:
        dst.write(data.astype("float32"), 1)


@pytest.mark.parametrize("stem", ["slope", "saz", "elevation"])
def test_a_geotiff_nodata_of_nan_marks_missing_cells(instance_copy, stem):
    """A float GeoTIFF's nodata value may be nan: its cells are NODATA (0), not a non-finite value."""
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    data = io.read_ascii_grid(folder / f"{stem}.asc").data.copy()
    data[ROW, COL] = np.nan
    _write_tif(folder / f"{stem}.tif", data, float("nan"), folder / f"{stem}.asc")
    (folder / f"{stem}.asc").unlink()
    lsc = load_instance(folder)
    arr = {"slope": lsc.slope_pct, "saz": lsc.aspect_deg, "elevation": lsc.elev_m}[stem]
    assert arr[CELL - 1] == 0 and arr.any()


def test_a_forest_geotiff_nodata_of_nan_is_nodata(instance_copy, tmp_path, capsys):
    folder = instance_copy("Sub20x20")
    data = io.read_ascii_grid(folder / "Forest.asc").data.copy()
    data[ROW, COL] = np.nan
    _write_tif(folder / "Forest.tif", data, float("nan"), folder / "Forest.asc")
    (folder / "Forest.asc").unlink()
    lsc = load_instance(folder)
    assert lsc.nodata is not None and np.flatnonzero(lsc.nodata).tolist() == [CELL - 1]
    code, err, out = _simulate(folder, tmp_path, capsys)
    _assert_one_line_error(code, err, out, f"cell {CELL}", "is NODATA")


@pytest.mark.parametrize("stem", ["elevation", "slope", "saz"])
def test_a_terrain_grid_of_another_shape_is_named_where_data_csv_gives_its_values(
    stem, instance_copy, tmp_path, capsys
):
    """Sub20x20's Data.csv gives every terrain column, so its grids are not read; one of another shape
    is named on stderr (not an error: Cell2Fire's own Sub40x40 has such grids), and the fire is the same."""
    from pyroswarm.cli import main

    folder = instance_copy("Sub20x20")
    clean = load_instance(folder)
    lines = (folder / f"{stem}.asc").read_text().splitlines()
    head = [f"ncols {int(line.split()[1]) - 1}" if line.lower().startswith("ncols") else line for line in lines[:6]]
    body = [" ".join(line.split()[:-1]) for line in lines[6:] if line.strip()]
    (folder / f"{stem}.asc").write_text("\n".join(head + body) + "\n")
    capsys.readouterr()
    assert (
        main(
            ["simulate", "--instance", str(folder), "--hours", "1", "--ignition", "95", "--out", str(tmp_path / "out")]
        )
        == 0
    )
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning:")]
    assert len(err) == 1 and f"{stem}.asc: ignored; Data.csv gives its values, and the grid is 20x19" in err[0], err
    assert np.array_equal(load_instance(folder).slope_pct, clean.slope_pct)
