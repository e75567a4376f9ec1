"""The run folder's analyst outputs: sorties.csv, scenario.toml (reruns the same episode) and
episode.geojson (map coordinates; WGS84 where the landscape has a .prj)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import bundled_scenarios, load_scenario
from pyroswarm.mission.episode import TIMING_KEYS


def _run(tmp_path, scenario, planner="mip-ccro", name="run", seed="2"):
    out = tmp_path / name
    assert main(["run", "--scenario", str(scenario), "--planner", planner, "--seed", seed, "--out", str(out)]) == 0
    return out


def test_sorties_csv_accounts_for_every_planned_sortie(tmp_path):
    out = _run(tmp_path, "forest20-d")
    slots = list(csv.DictReader((out / "slots.csv").open()))
    rows = list(csv.DictReader((out / "sorties.csv").open()))
    assert len(rows) == sum(int(s["sorties_planned"]) for s in slots) > 0
    assert sum(r["delivered"] == "true" for r in rows) == sum(int(s["drops"]) for s in slots)
    scn = load_scenario("forest20-d")
    cols = 20
    for r in rows:
        assert int(r["cell"]) - 1 == int(r["row"]) * cols + int(r["col"])  # 1-based Cell2Fire ids
        assert r["base"] in {b.name for b in scn.bases}
        if r["depart_min_from_slot_start"]:
            assert (
                float(r["depart_min_from_slot_start"])
                <= float(r["drop_min_from_slot_start"])
                <= float(r["return_min_from_slot_start"])
            )
        reason = r["reason"]
        if r["delivered"] == "true":
            assert reason == "put out" if r["cell_put_out"] == "true" else reason.startswith("wasted")
        else:
            assert reason.startswith(("lost", "not flown"))
    # a cell is put out in a slot exactly when it got all its drops: the put-out rows per slot match
    for s in slots:
        put = {r["cell"] for r in rows if r["slot"] == s["slot"] and r["cell_put_out"] == "true"}
        assert len(put) == int(s["quenched"])


def test_scenario_toml_reruns_the_same_episode(tmp_path):
    for name in bundled_scenarios():
        scn = load_scenario(name)
        from pyroswarm.config import scenario_toml

        (tmp_path / f"{name}.toml").write_text(scenario_toml(scn))
        back = load_scenario(tmp_path / f"{name}.toml")
        assert back == scn and back.values() == scn.values(), name
    first = _run(tmp_path, "forest20-c", name="a")
    again = _run(tmp_path, first / "scenario.toml", name="b")
    a, b = (json.loads((p / "summary.json").read_text()) for p in (first, again))
    for k in set(a) - set(TIMING_KEYS) - {"scenario"}:
        assert a[k] == b[k], k
    assert (first / "sorties.csv").read_text() == (again / "sorties.csv").read_text()


def test_geojson_has_bases_sorties_and_fire_in_grid_units_without_a_prj(tmp_path):
    out = _run(tmp_path, "forest20-c")
    gj = json.loads((out / "episode.geojson").read_text())
    kinds = [f["properties"]["kind"] for f in gj["features"]]
    rows = list(csv.DictReader((out / "sorties.csv").open()))
    flown = sum(bool(r["depart_min_from_slot_start"]) for r in rows)
    assert kinds.count("base") == 3 and kinds.count("sortie") == flown
    slots = list(csv.DictReader((out / "slots.csv").open()))
    fires = [f for f in gj["features"] if f["properties"]["kind"] == "fire"]
    assert [f["properties"]["burning_cells"] for f in fires] == [int(s["burning"]) for s in slots]
    assert len(fires[0]["geometry"]["coordinates"]) >= 1
    assert "grid map units" in gj["pyroswarm"]["coordinates"]
    # Sub20x20's Forest.asc lies at xllcorner 457900, yllcorner 5716800 (100 m cells, 20 x 20)
    xs = [p[0] for f in fires for poly in f["geometry"]["coordinates"] for p in poly[0]]
    ys = [p[1] for f in fires for poly in f["geometry"]["coordinates"] for p in poly[0]]
    assert 457900 <= min(xs) and max(xs) <= 459900 and 5716800 <= min(ys) and max(ys) <= 5718800


def test_geojson_is_wgs84_where_the_landscape_has_a_prj(tmp_path):
    pytest.importorskip("pyproj")
    text = bundled_scenarios()["forest20-c"].read_text().replace('instance = "Sub20x20"', 'instance = "400cellsC1"')
    (tmp_path / "c1.toml").write_text(text)
    out = _run(tmp_path, tmp_path / "c1.toml", planner="greedy")
    gj = json.loads((out / "episode.geojson").read_text())
    assert gj["pyroswarm"]["coordinates"].startswith("WGS84")
    pts = [f["geometry"]["coordinates"] for f in gj["features"] if f["properties"]["kind"] == "base"]
    # 400cellsC1's Forest.prj: NAD83, transverse Mercator on 117 W (Alberta), grid near 51.6 N, 117.6 W
    for lon, lat in pts:
        assert -117.7 < lon < -117.5 and 51.6 < lat < 51.7


def _polygons(gj, kind):
    from shapely.geometry import shape

    return [(f, shape(f["geometry"])) for f in gj["features"] if f["properties"]["kind"] == kind]


def test_geojson_polygons_are_valid_one_perimeter_a_slot(tmp_path):
    """Every fire, perimeter and footprint polygon is valid by the OGC rules (shapely), exteriors
    counter-clockwise as RFC 7946 asks, and each covers exactly its cells' area."""
    from shapely.geometry import Polygon

    out = _run(tmp_path, "sub40-two-fronts")
    gj = json.loads((out / "episode.geojson").read_text())
    slots = list(csv.DictReader((out / "slots.csv").open()))
    cell = gj["pyroswarm"]["cell_size_m"] ** 2
    perimeters = _polygons(gj, "perimeter")
    assert [f["properties"]["slot"] for f, _ in perimeters] == [int(s["slot"]) for s in slots]
    for kind, count in (("fire", "burning_cells"), ("perimeter", "cells"), ("footprint", None)):
        for f, geom in _polygons(gj, kind):
            assert geom.is_valid, (kind, f["properties"])
            for ring in f["geometry"]["coordinates"]:
                assert Polygon(ring[0]).exterior.is_ccw  # (a hole, if any, runs the other way)
            if count is not None:
                assert geom.area == pytest.approx(f["properties"][count] * cell)
    grown = [g.area for _, g in perimeters]
    assert grown == sorted(grown)  # the fire's reach only grows


def test_geojson_lonlat_round_trips_to_the_grid(tmp_path):
    """Where the landscape has a .prj, the perimeter's corners map back onto cell corners of the grid."""
    pyproj = pytest.importorskip("pyproj")
    from pyroswarm.fire.landscape import load_instance
    from pyroswarm.report.geo import _arcinfo_proj

    text = bundled_scenarios()["forest20-c"].read_text().replace('instance = "Sub20x20"', 'instance = "400cellsC1"')
    (tmp_path / "c1.toml").write_text(text)
    out = _run(tmp_path, tmp_path / "c1.toml", planner="greedy")
    gj = json.loads((out / "episode.geojson").read_text())
    lsc = load_instance("400cellsC1")
    crs = pyproj.CRS.from_proj4(_arcinfo_proj(lsc.crs_text))
    back = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    for f, geom in _polygons(gj, "perimeter"):
        assert geom.is_valid
        for lon, lat in f["geometry"]["coordinates"][0][0]:
            x, y = back.transform(lon, lat)
            c, r = (x - lsc.xll) / lsc.cell_size_m, (y - lsc.yll) / lsc.cell_size_m
            assert abs(c - round(c)) < 1e-3 and abs(r - round(r)) < 1e-3  # on a cell corner, to 0.1 m


def test_fire_and_arrival_rasters_match_the_episode_and_its_geojson(tmp_path):
    """fire.tif holds the last frame, arrival.tif the first slot each cell was seen reached (x slot
    minutes), on the grid's own corner and cell size; the final perimeter's cells are the reached ones."""
    rasterio = pytest.importorskip("rasterio")
    from shapely.geometry import Point

    out = _run(tmp_path, "sub40-two-fronts")
    gj = json.loads((out / "episode.geojson").read_text())
    slots = list(csv.DictReader((out / "slots.csv").open()))
    with rasterio.open(out / "fire.tif") as src:
        fire, t = src.read(1), src.transform
    with rasterio.open(out / "arrival.tif") as src:
        arrival, nodata = src.read(1), src.nodata
    reached = np.isin(fire, (1, 2, 3))
    assert ((arrival != nodata) == reached).all()  # what the fire reached has an arrival, the rest none
    assert arrival[reached].min() == 0 and arrival.max() <= len(slots) * 60
    assert np.isin(fire, (0, 1, 2, 3, 4)).all()
    footprint = next(shape for f, shape in _polygons(gj, "footprint"))
    cs = gj["pyroswarm"]["cell_size_m"]
    for r, c in zip(*np.nonzero(reached), strict=True):  # every reached cell's centre lies in the footprint
        x, y = t @ (c + 0.5, r + 0.5)
        assert footprint.contains(Point(x, y)), (r, c)
    assert footprint.area == pytest.approx(reached.sum() * cs * cs)


def test_the_rasters_carry_the_landscapes_coordinate_system(tmp_path):
    """On a landscape with a .prj, fire.tif has its coordinate system: a cell centre goes to longitude,
    latitude where episode.geojson puts the grid (Alberta), and back onto the same cell."""
    rasterio = pytest.importorskip("rasterio")
    pytest.importorskip("pyproj")
    from rasterio.warp import transform

    text = bundled_scenarios()["forest20-c"].read_text().replace('instance = "Sub20x20"', 'instance = "400cellsC1"')
    (tmp_path / "c1.toml").write_text(text)
    out = _run(tmp_path, tmp_path / "c1.toml", planner="greedy")
    with rasterio.open(out / "fire.tif") as src:
        crs, t, shape = src.crs, src.transform, src.shape
    assert crs is not None
    for r, c in ((0, 0), (shape[0] - 1, shape[1] - 1), (7, 12)):
        x, y = t @ (c + 0.5, r + 0.5)
        (lon,), (lat,) = transform(crs, "EPSG:4326", [x], [y])
        assert -117.7 < lon < -117.5 and 51.6 < lat < 51.7
        (bx,), (by,) = transform("EPSG:4326", crs, [lon], [lat])
        col, row = ~t @ (bx, by)
        assert (int(row), int(col)) == (r, c)
