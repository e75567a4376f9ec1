"""The probe table of bad instance folders: for each file an instance folder may hold (Forest.asc's
header and body, fbp_lookup_table.csv, Weather.csv's columns, IgnitionPoints.csv / Ignitions.csv,
the terrain grids' headers and bodies), values a careless or hostile user might write (nan, inf,
-inf, negative, huge, text, empty, a fraction where an integer belongs), each written into a copy of
Sub20x20 and run through `pyroswarm simulate`. A bad value must end in exit 2 with one line on stderr
naming the file, no traceback and no output folder; the variants that are the same data written
differently (a byte order mark, CRLF line ends, "2.0" for 2, a header value that changes no cell)
must run and write the very grids of the clean instance.

The table is generated from the lists below, so a header key or a weather column added to them is
probed in every file that has it."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pyroswarm.cli import main
from pyroswarm.fire.landscape import bundled_instance_dir

ERROR, SAME = "error", "same"
BOM = b"\xef\xbb\xbf"
HEADER_KEYS = ("ncols", "nrows", "xllcorner", "yllcorner", "cellsize", "NODATA_value")
GRIDS = ("Forest.asc", "elevation.asc", "slope.asc", "saz.asc")
# the terrain grids are read only where Data.csv lacks their columns: their probes drop Data.csv
DROP = {
    "Forest.asc": (),
    "elevation.asc": ("Data.csv",),
    "slope.asc": ("Data.csv",),
    "saz.asc": ("Data.csv",),
    "fbp_lookup_table.csv": (),
    "Weather.csv": (),
    "Ignitions.csv": (),
    "IgnitionPoints.csv": ("Ignitions.csv",),
    "Data.csv": (),
}


def header_values(key: str) -> list[tuple[str, str, str]]:
    """(label, value written, outcome) for one header key of a 20x20 grid of 100 m cells."""
    out = [
        ("nan", "nan", ERROR),
        ("inf", "inf", ERROR),
        ("-inf", "-inf", ERROR),
        ("text", "twenty", ERROR),
        ("empty", "", ERROR),
        ("two-values", "1 2", ERROR),
    ]
    if key in ("ncols", "nrows"):
        out += [
            ("negative", "-20", ERROR),
            ("zero", "0", ERROR),
            ("huge", "1e300", ERROR),
            ("past-cell-cap", "1e9", ERROR),
            ("fraction", "20.5", ERROR),
            ("one-more", "21", ERROR),
            ("integer-as-float", "20.0", SAME),
        ]
    elif key == "cellsize":
        out += [
            ("negative", "-100", ERROR),
            ("zero", "0", ERROR),
            ("huge", "1e300", ERROR),
            ("past-100km", "100001", ERROR),
            ("integer-as-float", "100.0", SAME),
        ]
    else:  # a corner or the nodata marker: any finite number is a valid one, and changes no cell here
        out += [("negative", "-5", SAME), ("huge", "1e300", SAME), ("fraction", "0.5", SAME)]
    return out


def set_header(text: str, key: str, value: str) -> str:
    lines = text.split("\n")
    for k, line in enumerate(lines):
        parts = line.split()
        if parts and parts[0].lower() == key.lower():
            lines[k] = f"{parts[0]} {value}".rstrip()
            return "\n".join(lines)
    raise AssertionError(f"no header {key}")


def set_body(text: str, value: str, line_no: int = 10, col: int = 4) -> str:
    """Grid value `col` of line `line_no` (1-based) replaced; an empty value drops it."""
    lines = text.split("\n")
    parts = lines[line_no - 1].split()
    parts[col] = value
    lines[line_no - 1] = " ".join(p for p in parts if p)
    return "\n".join(lines)


def body_values(grid: str) -> list[tuple[str, str, str]]:
    out = [
        ("nan", "nan", ERROR),
        ("inf", "inf", ERROR),
        ("-inf", "-inf", ERROR),
        ("text", "x", ERROR),
        ("empty", "", ERROR),
    ]
    if grid == "Forest.asc":  # fuel codes: integers in the lookup table
        out += [
            ("negative", "-2", ERROR),
            ("huge", "1e300", ERROR),
            ("fraction", "2.5", ERROR),
            ("not-in-lookup", "77", ERROR),
        ]
    return out


def csv_cell(text: str, line_no: int, column: str, value: str) -> str:
    """The cell of `column` (by header name) on line `line_no` (1-based) of a CSV text replaced."""
    lines = text.split("\n")
    header = [h.strip() for h in lines[0].split(",")]
    cells = lines[line_no - 1].split(",")
    cells[header.index(column)] = value
    lines[line_no - 1] = ",".join(cells)
    return "\n".join(lines)


NUMBER_BAD = [("nan", "nan"), ("inf", "inf"), ("-inf", "-inf"), ("text", "fast"), ("empty", "")]
WEATHER = {
    "WS": [("negative", "-1"), ("huge", "1e300"), ("past-300", "300.5")],
    "WD": [("negative", "-1"), ("huge", "1e300"), ("past-360", "720")],
    "FFMC": [("negative", "-1"), ("huge", "1e300"), ("past-101", "101.5")],
    "BUI": [("negative", "-1"), ("huge", "1e300"), ("past-1000", "1000.5")],
}
WEATHER_SAME = {"WS": "21.0", "WD": "225.0", "FFMC": "90.0", "BUI": "60.0"}  # row 2's values, as floats
IGNITION_BAD = [
    ("negative", "-5"),
    ("zero", "0"),
    ("huge", "1e300"),
    ("past-grid", "401"),
    ("fraction", "381.5"),
    ("fraction-low", "380.9"),
]
LOOKUP_BAD = [("negative", "-2"), ("huge", "1e300"), ("fraction", "2.5"), ("duplicate", "1")]


def probes():
    """(file, edit of its text, outcome) for every probe."""
    for grid in GRIDS:
        for key in HEADER_KEYS:
            for label, value, outcome in header_values(key):
                yield pytest.param(
                    grid, lambda t, k=key, v=value: set_header(t, k, v), outcome, id=f"{grid}-{key}-{label}"
                )
        for label, value, outcome in body_values(grid):
            yield pytest.param(grid, lambda t, v=value: set_body(t, v), outcome, id=f"{grid}-body-{label}")
        yield pytest.param(grid, lambda t: t.rstrip("\n").rsplit("\n", 1)[0] + "\n", ERROR, id=f"{grid}-row-missing")
        yield pytest.param(
            grid,
            lambda t: t.rstrip("\n") + "\n" + t.rstrip("\n").rsplit("\n", 1)[1] + "\n",
            ERROR,
            id=f"{grid}-row-extra",
        )
    for label, value in NUMBER_BAD + LOOKUP_BAD:
        yield pytest.param(
            "fbp_lookup_table.csv",
            lambda t, v=value: csv_cell(t, 3, "grid_value", v),
            ERROR,
            id=f"fbp_lookup_table.csv-grid_value-{label}",
        )
    yield pytest.param(
        "fbp_lookup_table.csv",
        lambda t: csv_cell(t, 3, "grid_value", "2.0"),
        SAME,
        id="fbp_lookup_table.csv-grid_value-integer-as-float",
    )
    for label, value in (("empty", ""), ("unknown", "Z-9"), ("number", "2")):
        yield pytest.param(
            "fbp_lookup_table.csv",
            lambda t, v=value: csv_cell(t, 3, "fuel_type", v),
            ERROR,
            id=f"fbp_lookup_table.csv-fuel_type-{label}",
        )
    yield pytest.param(
        "fbp_lookup_table.csv",
        lambda t: t.replace("grid_value", "value", 1),
        ERROR,
        id="fbp_lookup_table.csv-no-grid_value-column",
    )
    for col, extra in WEATHER.items():
        for label, value in NUMBER_BAD + extra:
            yield pytest.param(
                "Weather.csv", lambda t, c=col, v=value: csv_cell(t, 3, c, v), ERROR, id=f"Weather.csv-{col}-{label}"
            )
        yield pytest.param(
            "Weather.csv", lambda t, c=col: csv_cell(t, 2, c, WEATHER_SAME[c]), SAME, id=f"Weather.csv-{col}-as-float"
        )
        yield pytest.param(
            "Weather.csv",
            lambda t, c=col: t.replace(f",{c},", ",XX,", 1),
            ERROR,
            id=f"Weather.csv-{col}-column-missing",
        )
    yield pytest.param("Weather.csv", lambda t: t.split("\n", 1)[0] + "\n", ERROR, id="Weather.csv-no-rows")
    for name in ("Ignitions.csv", "IgnitionPoints.csv"):
        for label, value in NUMBER_BAD + IGNITION_BAD:
            yield pytest.param(name, lambda t, v=value: csv_cell(t, 2, "Ncell", v), ERROR, id=f"{name}-Ncell-{label}")
        yield pytest.param(name, lambda t: csv_cell(t, 2, "Ncell", "381.0"), SAME, id=f"{name}-Ncell-integer-as-float")
        yield pytest.param(name, lambda t: t.replace("Ncell", "cell"), ERROR, id=f"{name}-no-Ncell-column")
    # the same data written differently: a byte order mark, CRLF line ends, both
    for name in (*GRIDS, "fbp_lookup_table.csv", "Weather.csv", "Ignitions.csv", "IgnitionPoints.csv", "Data.csv"):
        yield pytest.param(name, "bom", SAME, id=f"{name}-bom")
        yield pytest.param(name, "crlf", SAME, id=f"{name}-crlf")
        yield pytest.param(name, "bom+crlf", SAME, id=f"{name}-bom-crlf")
    # a weather file whose first column is one that is read: the mark would have hidden it
    yield pytest.param(
        "Weather.csv",
        lambda t: (
            "WS,WD,FFMC,BUI\n"
            + "\n".join(",".join(r.split(",")[i] for i in (5, 6, 7, 11)) for r in t.strip().split("\n")[1:])
            + "\n"
        ),
        "bom-first",
        id="Weather.csv-bom-first-column-read",
    )


PROBES = list(probes())


def _instance(tmp: Path, drop: tuple[str, ...]) -> Path:
    dst = tmp / "Sub20x20"
    shutil.copytree(bundled_instance_dir("Sub20x20"), dst)
    for f in drop:
        (dst / f).unlink()
    return dst


def _argv(folder: Path, out: Path, name: str) -> list[str]:
    argv = ["simulate", "--instance", str(folder), "--hours", "2", "--out", str(out)]
    return argv if name in ("Ignitions.csv", "IgnitionPoints.csv") else argv + ["--ignition", "95"]


def _grids(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted((out / "Grids").rglob("*.csv"))}


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """file probed -> the grids simulate writes on the untouched instance (the same files dropped)."""
    cache: dict = {}

    def get(name: str) -> dict[str, bytes]:
        key = (DROP[name], name in ("Ignitions.csv", "IgnitionPoints.csv"))
        if key not in cache:
            tmp = tmp_path_factory.mktemp("clean")
            folder = _instance(tmp, DROP[name])
            assert main(_argv(folder, tmp / "out", name)) == 0
            cache[key] = _grids(tmp / "out")
            assert cache[key]
        return cache[key]

    return get


def _rewrite(path: Path, edit) -> None:
    raw = path.read_bytes()
    if edit in ("bom", "crlf", "bom+crlf"):
        if "crlf" in edit:
            raw = raw.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")
        if "bom" in edit:
            raw = BOM + raw
        path.write_bytes(raw)
        return
    if edit == "bom-first":
        raise AssertionError("handled by the caller")
    new = edit(raw.decode())
    assert new != raw.decode(), "the probe changed nothing"
    path.write_bytes(new.encode())


@pytest.mark.parametrize(("name", "edit", "outcome"), PROBES)
def test_instance_probe(name, edit, outcome, tmp_path, capsys, clean):
    folder = _instance(tmp_path, DROP[name])
    out = tmp_path / "out"
    path = folder / name
    if outcome == "bom-first":  # the weather rewritten with WS first, then marked: same weather, same grids
        text = path.read_text()
        header = text.split("\n", 1)[0].split(",")
        assert [header[i] for i in (5, 6, 7, 11)] == ["WS", "WD", "FFMC", "BUI"]
        path.write_bytes(BOM + edit(text).encode())
        outcome = SAME
    else:
        _rewrite(path, edit)
    code = main(_argv(folder, out, name))
    err = capsys.readouterr().err
    if outcome == ERROR:
        assert code == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        assert name in lines[0], lines[0]
        assert not out.exists()
    else:
        assert code == 0, err
        assert _grids(out) == clean(name)


def test_the_table_is_large_and_covers_every_file():
    names = {p.values[0] for p in PROBES}
    assert names == set(DROP) and len(PROBES) >= 200
    assert sum(p.values[2] == SAME for p in PROBES) >= 30  # accepted variants, each against the clean grids
