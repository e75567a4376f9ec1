"""Landscapes: bundled instances, Data.csv vs rasters, fuel names, the synthetic generator."""

from __future__ import annotations

import numpy as np
import pytest

from pyroswarm.errors import InputError
from pyroswarm.fire import io
from pyroswarm.fire.generate import generate_patchy, homogeneous, slope_aspect
from pyroswarm.fire.landscape import load_instance, parse_fuel_name


@pytest.mark.parametrize(
    ("name", "shape", "nonfuel"), [("Sub20x20", (20, 20), 93), ("Sub40x40", (40, 40), 156), ("400cellsC1", (20, 20), 0)]
)
def test_bundled_instances(name, shape, nonfuel):
    lsc = load_instance(name)
    assert (lsc.rows, lsc.cols) == shape and lsc.cell_size_m == 100
    assert int((~lsc.burnable).sum()) == nonfuel  # counts given in the reference README


def test_fuel_types_follow_the_lookup_table():
    lsc = load_instance("Sub40x40")
    grid = io.read_ascii_grid(lsc.folder / "Forest.asc").data.reshape(-1)
    assert set(lsc.fuel[grid == 2]) == {2}  # grid value 2 = Boreal Spruce, C-2
    assert set(lsc.fuel[grid == 31]) == {14}  # 31 = Matted Grass, O-1a
    assert set(lsc.fuel[grid == 101]) == {19}


def test_data_csv_wins_over_rasters_as_in_cell2fire():
    # Sub40x40's slope.asc is a 20x20 grid and its Data.csv has slope for the first 400 cells only;
    # the Cell2Fire binary reads Data.csv, so does pyroswarm.
    lsc = load_instance("Sub40x40")
    assert np.count_nonzero(lsc.slope_pct[:400]) > 300
    assert not lsc.slope_pct[400:].any()


def test_rasters_used_without_data_csv(instance_copy):
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    from_rasters = load_instance(folder)
    from_data = load_instance("Sub20x20")
    assert np.array_equal(from_rasters.slope_pct, from_data.slope_pct)
    assert np.array_equal(from_rasters.aspect_deg, from_data.aspect_deg)
    assert np.array_equal(from_rasters.fuel, from_data.fuel)


def test_mismatched_raster_is_an_error(instance_copy):
    # without Data.csv, Sub40x40's 20x20 slope.asc would give the 40x40 landscape no slope at all
    folder = instance_copy("Sub40x40", drop=("Data.csv",))
    with pytest.raises(InputError, match=r"slope.asc: grid is 20x20 \(rows x cols\), expected 40x40 as Forest.asc"):
        load_instance(folder)


def test_fuel_code_missing_from_lookup(instance_copy):
    folder = instance_copy("Sub20x20")
    lines = (folder / "fbp_lookup_table.csv").read_text().splitlines()
    (folder / "fbp_lookup_table.csv").write_text("\n".join(l for l in lines if not l.startswith("2,")) + "\n")
    with pytest.raises(
        InputError,
        match=r"Forest.asc: fuel code 2 \(first at row \d+, col \d+\) is not in "
        r"fbp_lookup_table.csv",
    ):
        load_instance(folder)


def test_unknown_instance_name():
    with pytest.raises(InputError, match="not a folder and not a bundled instance"):
        load_instance("Sub30x30")


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("C-2", (2, None, None)),
        ("O1a", (14, None, None)),
        ("M-1 (25 PC)", (10, 25.0, None)),
        ("M-3/M-4 (05 PDF)", (12, None, 5.0)),
        ("Non-fuel", (19, None, None)),
        ("NF", (19, None, None)),
        ("D-1/D-2", (8, None, None)),
    ],
)
def test_parse_fuel_name(name, expected):
    assert parse_fuel_name(name) == expected


def test_ignition_checks():
    lsc = load_instance("Sub20x20")
    with pytest.raises(InputError, match=r"cell 401 is out of range for Sub20x20 \(expected 1..400\)"):
        lsc.check_ignition(401)
    nf = int(np.flatnonzero(~lsc.burnable)[0]) + 1
    with pytest.raises(InputError, match=f"cell {nf} .* is non-fuel"):
        lsc.check_ignition(nf)


def test_generator_is_seeded_and_honours_its_settings():
    a = generate_patchy(
        60, 50, np.random.default_rng(3), fuel_types=("C-2", "O-1a", "C-3"), nonfuel_fraction=0.2, relief_m=50
    )
    b = generate_patchy(
        60, 50, np.random.default_rng(3), fuel_types=("C-2", "O-1a", "C-3"), nonfuel_fraction=0.2, relief_m=50
    )
    c = generate_patchy(
        60, 50, np.random.default_rng(4), fuel_types=("C-2", "O-1a", "C-3"), nonfuel_fraction=0.2, relief_m=50
    )
    assert np.array_equal(a.fuel, b.fuel) and np.array_equal(a.slope_pct, b.slope_pct)
    assert not np.array_equal(a.fuel, c.fuel)
    assert set(np.unique(a.fuel)) == {2, 3, 14, 19}
    assert abs((a.fuel == 19).mean() - 0.2) < 0.01
    assert a.slope_pct.max() > 0
    # patchy: a cell's right neighbour shares its fuel far more often than by chance
    grid = a.fuel.reshape(60, 50)
    assert (grid[:, 1:] == grid[:, :-1]).mean() > 0.6


def test_slope_aspect_of_planes():
    rows = np.arange(30)[:, None] * np.ones((1, 30))
    cols = rows.T
    north_up = 1000.0 + (29 - rows) * 10.0  # 10 m per 100 m cell, rising to the north: faces south
    slope, aspect = slope_aspect(north_up, 100.0)
    assert np.allclose(slope, 10.0) and np.allclose(aspect, 180.0)
    east_up = 1000.0 + cols * 20.0  # rising to the east: faces west
    slope, aspect = slope_aspect(east_up, 100.0)
    assert np.allclose(slope, 20.0) and np.allclose(aspect, 270.0)


def test_flat_generator_and_homogeneous():
    assert not generate_patchy(30, 30, np.random.default_rng(0), relief_m=0.0).slope_pct.any()
    h = homogeneous(3, 4, "C-2")
    assert h.n_cells == 12 and h.burnable.all() and set(h.fuel) == {2}


def _to_geotiff(asc, tif, *, bands=1, cell=None, dtype="float32"):
    """Write an ESRI ASCII grid as a GeoTIFF with the same georeference (rasterio)."""
    rasterio = pytest.importorskip("rasterio")
    from affine import Affine  # rasterio's own dependency

    g = io.read_ascii_grid(asc)
    rows, cols = g.data.shape
    cx, cy = cell or (g.cellsize, g.cellsize)
    transform = Affine(cx, 0.0, g.xll, 0.0, -cy, g.yll + rows * cy)  # north-up: x = col, y = -row
    with rasterio.open(
        tif,
        "w",
        driver="GTiff",
        height=rows,
        width=cols,
        count=bands,
        dtype=dtype,
        transform=transform,
        nodata=g.nodata,
    ) as dst:
        for b in range(1, bands + 1):
            dst.write(g.data.astype(dtype), b)


def test_geotiff_landscape_equals_the_ascii_one(instance_copy):
    """Forest, elevation, slope and aspect as GeoTIFFs: the same landscape as from the .asc files."""
    folder = instance_copy("Sub20x20", drop=("Data.csv",))
    for stem in ("Forest", "elevation", "slope", "saz"):
        _to_geotiff(folder / f"{stem}.asc", folder / f"{stem}.tif", dtype="int16" if stem == "Forest" else "float64")
    from_asc = load_instance(folder)
    for stem in ("Forest", "elevation", "slope", "saz"):
        (folder / f"{stem}.asc").unlink()
    from_tif = load_instance(folder)
    for key in ("fuel", "slope_pct", "aspect_deg", "elev_m", "pc_pct", "pdf_pct"):
        assert np.array_equal(getattr(from_asc, key), getattr(from_tif, key)), key
    assert (from_tif.rows, from_tif.cols, from_tif.cell_size_m) == (20, 20, 100)
    assert from_asc.slope_pct.any()  # the comparison covers real terrain, not flat ground


def test_geotiff_errors_name_the_file(instance_copy, monkeypatch):
    folder = instance_copy("Sub20x20")
    _to_geotiff(folder / "Forest.asc", folder / "Forest.tif", bands=2)
    (folder / "Forest.asc").unlink()
    with pytest.raises(InputError, match=r"Forest.tif: expected a single-band raster, got 2 bands"):
        load_instance(folder)
    _to_geotiff(folder / "elevation.asc", folder / "Forest.tif", cell=(100.0, 50.0))
    with pytest.raises(InputError, match=r"Forest.tif: expected square cells"):
        load_instance(folder)
    (folder / "Forest.tif").write_bytes(b"II*\x00 not really a tiff")
    with pytest.raises(InputError, match=r"Forest.tif: cannot read GeoTIFF"):
        load_instance(folder)
    monkeypatch.setitem(__import__("sys").modules, "rasterio", None)  # rasterio not installed
    with pytest.raises(InputError, match=r"Forest.tif: reading GeoTIFF needs rasterio.*pyroswarm\[geotiff\]"):
        load_instance(folder)


def test_fractional_fuel_codes_are_refused(instance_copy):
    folder = instance_copy("Sub20x20")
    text = (folder / "Forest.asc").read_text().splitlines()
    header = [l for l in text if l.split() and l.split()[0].lower() in io._HEADER_KEYS]
    body = text[len(header) :]
    body[3] = " ".join(["2.5"] + body[3].split()[1:])
    (folder / "Forest.asc").write_text("\n".join(header + body) + "\n")
    with pytest.raises(InputError, match=r"Forest.asc: fuel codes must be integers, got 2.5 \(first at row 3, col 0\)"):
        load_instance(folder)
