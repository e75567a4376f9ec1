"""LANDFIRE inputs under fuel_system "sb40": the engine's Rothermel runs against Behave's built-in fuel
models and against FlamMap's grids on the bundled Worcester, VT clip, and the LANDFIRE raster names of an
instance folder (fbfm40, slope, aspect, elevation, cc, ch, cbh, cbd) with their faults."""

from __future__ import annotations

import importlib.util
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pyrothermel = pytest.importorskip("pyrothermel")
rasterio = pytest.importorskip("rasterio")

from pyroswarm.cli import main  # noqa: E402
from pyroswarm.errors import InputError  # noqa: E402
from pyroswarm.fire.landscape import BUNDLED, BUNDLED_SB40, bundled_instance_dir, load_instance  # noqa: E402
from pyroswarm.fire.sb40 import BURNABLE, FuelMoisture, rothermel_rates  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLIP = "worcester-vt-lf"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_sb40_flammap", ROOT / "benchmarks" / "bench_sb40_flammap.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _builtin(code: int, ws_kmh: float, slope_deg: float, aspect: float, wd: float, m: FuelMoisture):
    """Behave's own run of its built-in fuel model `code` (no custom model in between): head m/min, kW/m."""
    from pyrothermel import behave_core, modes, units

    models, species = behave_core.FuelModels(), behave_core.SpeciesMasterTable()  # the run holds references
    run = behave_core.BehaveRun(models, species)
    frac = units.FractionUnits.Fraction
    run.surface.updateSurfaceInputs(
        int(code),
        *m.as_tuple,
        frac,
        ws_kmh,
        units.SpeedUnits.KilometersPerHour,
        modes.WindHeightInputMode.TenMeter,
        wd,
        modes.WindAndSpreadOrientationMode.RelativeToNorth,
        slope_deg,
        units.SlopeUnits.Degrees,
        aspect,
        0.0,
        frac,
        0.0,
        units.LengthUnits.Meters,
        0.0,
        frac,
    )
    run.surface.doSurfaceRunInDirectionOfMaxSpread()
    out = (
        run.surface.getSpreadRate(units.SpeedUnits.MetersPerMinute),
        run.surface.getFirelineIntensity(units.FirelineIntensityUnits.KilowattsPerMeter),
    )
    del run  # before the tables it points into
    return out


def test_the_rates_are_behaves_built_in_fuel_models():
    """Every model, with wind and slope: the engine's head rate and intensity are those of Behave's
    built-in model. (A metric pyrothermel FuelModel round-trips its surface-area-to-volume ratios
    wrongly and would be off by up to a factor of 3 here.)"""
    m = FuelMoisture(0.06, 0.08, 0.10, 0.75, 0.60)
    for ws in (0.0, 20.0):
        r = rothermel_rates(
            BURNABLE,
            np.full(BURNABLE.size, 100 * math.tan(math.radians(15.0))),
            np.full(BURNABLE.size, 200.0),
            np.full(BURNABLE.size, ws),
            np.full(BURNABLE.size, 250.0),
            m,
        )
        for k, code in enumerate(BURNABLE):
            head, hfi = _builtin(int(code), ws, 15.0, 200.0, 250.0, m)
            assert r.hros[k] == pytest.approx(head, rel=1e-9), (int(code), ws)
            assert r.hfi[k] == pytest.approx(hfi, rel=1e-9), (int(code), ws)


def test_the_bundled_clip_loads_by_name_with_landfire_units():
    lsc = load_instance(CLIP, fuel_system="sb40")
    assert CLIP in BUNDLED_SB40 and CLIP not in BUNDLED  # random suites draw FBP instances from BUNDLED
    assert (lsc.rows, lsc.cols, lsc.cell_size_m) == (100, 100, 30.0) and "Albers" in lsc.crs_text
    assert len(np.unique(lsc.fuel[lsc.burnable])) >= 10 and np.ptp(lsc.elev_m) > 100
    with rasterio.open(bundled_instance_dir(CLIP) / "ch.tif") as src:
        stored = src.read(1).reshape(-1).astype(float)
    # LANDFIRE stores canopy height in m x 10 and bulk density in kg/m3 x 100
    assert np.allclose(lsc.canopy["ch"], stored / 10.0)
    assert 0 < lsc.canopy["cbd"].max() <= 0.6 and lsc.canopy["cc"].max() <= 100
    with rasterio.open(bundled_instance_dir(CLIP) / "aspect.tif") as src:
        flat = src.read(1).reshape(-1) == -1  # LANDFIRE's mark for 2 degrees of slope or less
    assert flat.any() and (lsc.aspect_deg[flat] == 0).all() and (lsc.slope_pct[flat] <= 4).all()
    with pytest.raises(InputError, match="fbfm40 grid of LANDFIRE codes needs fuel_system sb40"):
        load_instance(CLIP)  # FBP's default: no Forest grid and no lookup table


@pytest.fixture(scope="module")
def flammap():
    bench = _bench()
    lsc = load_instance(CLIP, fuel_system="sb40")
    theirs = bench.flammap_grids(lsc)
    surface = np.flatnonzero((theirs["type"] == 1) & lsc.burnable)
    return bench, lsc, theirs, surface


@pytest.mark.slow
def test_flammap_agrees_on_surface_cells_given_its_slopes(flammap):
    """With the slope in whole degrees, as FlamMap's landscape file holds it, the engine's head rate,
    flame length and intensity are FlamMap's on its surface-fire cells. The bound sits above the 90th
    percentiles measured (benchmarks/results/2026-12-18-sb40-flammap.md) and well under what the slope
    rounding alone makes, so it tells a change in the slope's treatment (or in any unit) from FlamMap's."""
    bench, lsc, theirs, surface = flammap
    ours = bench.engine_grids(lsc, bench.slope_in_whole_degrees(lsc.slope_pct))
    assert surface.size > 0.9 * lsc.burnable.sum()
    for q, (median, p90) in bench.agreement(ours, theirs, surface).items():
        assert median < 0.005 and p90 < 0.005, (q, median, p90)
    assert bench.direction_error(ours, theirs, surface[lsc.slope_pct[surface] > 0]) < 0.5


@pytest.mark.slow
def test_flammap_agrees_within_the_slope_rounding_as_the_clip_is(flammap):
    """From LANDFIRE's whole-percent slopes the median relative error is what FlamMap's rounding of the
    slope to whole degrees makes (a few percent at most); a factor in any unit would be far above 5 %."""
    bench, lsc, theirs, surface = flammap
    a = bench.agreement(bench.engine_grids(lsc), theirs, surface)
    assert a["ros"][0] < 0.05 and a["fli"][0] < 0.05 and a["fl"][0] < 0.05, a


# --- the LANDFIRE raster names of an instance folder and their faults


def _folder(tmp_path, *names) -> Path:
    d = tmp_path / "lf"
    d.mkdir(parents=True)
    for name in names:
        shutil.copy(bundled_instance_dir(CLIP) / name, d / name)
    return d


def _rewrite(path: Path, data=None, **profile):
    with rasterio.open(path) as src:
        prof, arr = src.profile, src.read(1)
    prof.update(profile)
    arr = arr if data is None else data(arr)
    prof.update(height=arr.shape[0], width=arr.shape[1])
    path.unlink()
    with rasterio.open(path, "w", **prof) as dst:
        dst.write(arr, 1)


def _refused(capsys, folder: Path, fragment: str):
    with pytest.raises(InputError, match=fragment):
        load_instance(folder, fuel_system="sb40")
    code = main(
        [
            "simulate",
            "--instance",
            str(folder),
            "--fuel-system",
            "sb40",
            "--hours",
            "1",
            "--out",
            str(folder.parent / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and fragment.split(" ")[0] in err, err


def test_a_folder_of_landfire_names_reads_every_layer(tmp_path, capsys):
    d = _folder(tmp_path, "fbfm40.tif", "slope.tif", "aspect.tif", "elevation.tif", "cbd.tif")
    lsc = load_instance(d, fuel_system="sb40")
    assert set(lsc.canopy) == {"cbd"} and lsc.slope_pct.max() > 0 and lsc.elev_m.min() > 0
    assert "ignored" not in capsys.readouterr().err  # every LANDFIRE name is read
    bare = load_instance(_folder(tmp_path / "b", "fbfm40.tif"), fuel_system="sb40")
    assert bare.canopy is None and not bare.slope_pct.any()


def test_a_grid_of_another_shape_is_refused(tmp_path, capsys):
    d = _folder(tmp_path, "fbfm40.tif", "slope.tif")
    _rewrite(d / "slope.tif", data=lambda a: a[:-1])
    _refused(capsys, d, "slope.tif: grid is 99x100")


def test_a_grid_in_another_crs_or_place_is_refused(tmp_path, capsys):
    d = _folder(tmp_path, "fbfm40.tif", "aspect.tif")
    _rewrite(d / "aspect.tif", crs="EPSG:32618")
    _refused(capsys, d, r"aspect.tif: coordinate system EPSG:32618, expected EPSG:5070")
    (d / "aspect.tif").unlink()
    shutil.copy(bundled_instance_dir(CLIP) / "cc.tif", d / "cc.tif")
    with rasterio.open(d / "cc.tif") as src:
        t = src.transform
    _rewrite(d / "cc.tif", transform=rasterio.Affine(t.a, t.b, t.c + 30.0, t.d, t.e, t.f))
    _refused(capsys, d, r"cc.tif: grid has cell size 30 and lower-left corner")


def test_two_files_for_one_grid_are_refused(tmp_path, capsys):
    d = _folder(tmp_path, "fbfm40.tif", "aspect.tif")
    shutil.copy(d / "aspect.tif", d / "saz.tif")
    _refused(capsys, d, r"aspect.tif: both saz.tif and aspect.tif give the same grid")
    (d / "saz.tif").unlink()
    shutil.copy(d / "fbfm40.tif", d / "Forest.tif")
    _refused(capsys, d, r"fbfm40.tif: both Forest.tif and fbfm40.tif give the same grid")


def test_a_canopy_value_out_of_landfires_range_is_refused(tmp_path, capsys):
    d = _folder(tmp_path, "fbfm40.tif", "cbd.tif")
    _rewrite(d / "cbd.tif", data=lambda a: np.where(a > 0, 300, a).astype(a.dtype))
    _refused(capsys, d, r"cbd.tif: values must be in 0..200 \(canopy bulk density")


# --- crown fire from the canopy layers (Scott & Reinhardt through Behave)


@pytest.mark.slow
def test_crown_fire_types_match_flammaps_on_the_clip(flammap):
    """Both take Van Wagner's initiation criterion, so the fire type agrees cell by cell; the bound
    leaves room for cells whose surface intensity sits at the threshold, where a rounding can tip them."""
    bench, lsc, theirs, _ = flammap
    ours = bench.crown_grids(lsc, bench.slope_in_whole_degrees(lsc.slope_pct))
    burn = lsc.burnable
    assert (ours["type"][burn] == theirs["type"][burn]).mean() >= 0.995
    passive = burn & (theirs["type"] == 2)
    assert passive.sum() >= 20 and (ours["type"][passive] == 2).mean() >= 0.95
    # FlamMap (Finney's method) spreads a passive crown fire at the surface rate
    surf = bench.engine_grids(lsc, bench.slope_in_whole_degrees(lsc.slope_pct))
    assert bench.agreement(surf, theirs, np.flatnonzero(passive))["ros"][0] < 0.005


def test_crown_fire_needs_a_canopy_and_wind_makes_it_active():
    from pyroswarm.fire.sb40 import _point, crown_fire

    m = FuelMoisture(0.06, 0.08, 0.10, 0.75, 0.60)
    bare = crown_fire(186, 30.0, 180.0, 20.0, 0.0, m, 0.0, 0.0, 0.0, 0.0)  # LANDFIRE's 0s: no canopy
    head, _, _, hfi, fl = _point(186, 30.0, 180.0, 20.0, 0.0, m.as_tuple)
    assert bare == (1, head, hfi, fl)
    canopy = dict(cc_pct=85.0, ch_m=19.0, cbh_m=0.6, cbd_kg_m3=0.3, foliar_moisture=1.2)
    calm = crown_fire(186, 0.0, 0.0, 0.0, 0.0, m, **canopy)
    steep = crown_fire(186, 100.0, 0.0, 0.0, 0.0, m, **canopy)
    windy = crown_fire(186, 100.0, 0.0, 30.0, 0.0, m, **canopy)
    assert calm[0] == 1 and steep[0] == 2 and windy[0] == 3
    assert windy[1] > steep[1] > calm[1] > 0 and windy[2] > steep[2]
    assert crown_fire(91, 0.0, 0.0, 30.0, 0.0, m, **canopy) == (0, 0.0, 0.0, 0.0)  # NB1 does not burn


@pytest.mark.slow
def test_the_crown_fire_drives_the_engines_spread_where_the_canopy_lets_it():
    """On the bundled clip, dry and in a strong wind: a class under a canopy that torches or crowns
    spreads at Behave's crown rate (head and intensity the crown run's), a surface class keeps its
    surface rate, and the fire with its canopy burns at least as far as without it."""
    from dataclasses import replace

    from pyroswarm.fire.engine import EngineSettings, FireSimulator
    from pyroswarm.fire.landscape import load_instance
    from pyroswarm.fire.sb40 import _point, crown_fire, parse_moisture
    from pyroswarm.fire.weather import constant_weather

    m = parse_moisture("D1L1")
    lsc = load_instance(CLIP, fuel_system="sb40")
    settings = EngineSettings(moisture=m)
    weather = constant_weather(50.0, 270.0)
    sim = FireSimulator(lsc, settings)
    rates = sim.rates(weather, 0)
    _, rep = lsc.cell_classes()
    kinds = {1: 0, 2: 0, 3: 0}
    for c in rep[lsc.burnable[rep]]:
        point = (float(lsc.slope_pct[c]), float(lsc.aspect_deg[c]), 50.0, 270.0)
        layers = [float(lsc.canopy[k][c]) for k in ("cc", "ch", "cbh", "cbd")]
        kind, final, hfi, _ = crown_fire(int(lsc.fuel[c]), *point, m, *layers, foliar_moisture=1.2)
        kinds[kind] += 1
        r, col = divmod(int(c), lsc.cols)
        if kind >= 2:
            assert rates["hros"][r, col] == pytest.approx(final, rel=1e-5), (c, kind)
            assert rates["hfi"][r, col] == pytest.approx(hfi, rel=1e-5), (c, kind)
        else:  # the surface run under the canopy's sheltered wind
            assert rates["hros"][r, col] == pytest.approx(
                _point(int(lsc.fuel[c]), *point, m.as_tuple, *layers[:3])[0], rel=1e-5
            )
    assert kinds[1] > 0 and kinds[2] > 0 and kinds[3] > 0  # surface, passive and active classes all occur
    dense = next(int(c) for c in rep if lsc.burnable[c] and lsc.canopy["cc"][c] >= 60 and lsc.canopy["ch"][c] > 5)
    open_, sheltered = (
        _point(int(lsc.fuel[dense]), 0.0, 0.0, 30.0, 270.0, m.as_tuple, *cover)[0]
        for cover in ((0.0, 0.0, 0.0), [float(lsc.canopy[k][dense]) for k in ("cc", "ch", "cbh")])
    )
    assert 0 < sheltered < open_  # a dense canopy slows the surface wind
    bare = FireSimulator(replace(lsc, canopy=None, _classes={}), settings)
    ign = [lsc.cell_id(50, 20)]
    with_canopy = sim.run(ign, weather, 4)[0, -1].sum()
    without = bare.run(ign, weather, 4)[0, -1].sum()
    assert with_canopy >= without > 0
