"""Scott & Burgan fuels (fuel_system "sb40"): the engine's rates against Behave's own point runs
(pyrothermel) for every fuel model at 3 moisture scenarios x 3 winds x 2 slopes, the elliptical
spread in the 8 neighbour directions against Behave's direction-of-interest runs, and the inputs."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

pyrothermel = pytest.importorskip("pyrothermel")

from pyroswarm.errors import InputError  # noqa: E402
from pyroswarm.fire.engine import NEIGHBOUR_AZIMUTH_DEG, EngineSettings, FireSimulator, directional_ros  # noqa: E402
from pyroswarm.fire.generate import generate_patchy  # noqa: E402
from pyroswarm.fire.landscape import load_instance  # noqa: E402
from pyroswarm.fire.sb40 import (  # noqa: E402
    ANDERSON_NAMES,
    SB40_NAMES,
    parse_moisture,
    rothermel_rates,
)
from pyroswarm.fire.weather import constant_weather  # noqa: E402

MODELS = sorted({**SB40_NAMES, **ANDERSON_NAMES})
SCENARIOS = ("D1L1", "D2L3", "D4L4")
WINDS = (0.0, 15.0, 40.0)  # 10-m open wind, km/h
SLOPES = (0.0, 40.0)  # percent


def behave(code: int, moisture: str, ws: float, slope_pct: float, wd: float = 270.0, aspect: float = 90.0):
    """One Behave run straight through pyrothermel's documented API: head (m/min, azimuth, kW/m) and
    the run object for directional rates. The fuel model is built in US units: pyrothermel 0.1.4's
    metric one holds its surface-to-volume ratios wrongly (tests/test_20_sb40_landfire.py checks the
    US one against Behave's own built-in models)."""
    m = parse_moisture(moisture)
    run = pyrothermel.PyrothermelRun(
        pyrothermel.FuelModel.from_existing(code, "us_standard"),
        pyrothermel.MoistureScenario(m.one_hour, m.ten_hour, m.hundred_hour, m.live_herbaceous, m.live_woody),
        ws,
        wind_input_mode="ten_meter",
        wind_direction=wd,
        slope=math.degrees(math.atan(slope_pct / 100)),
        aspect=aspect,
        canopy_cover=0.0,
        canopy_height=0.0,
        canopy_ratio=0.0,
    )
    head = run.run_surface_fire_in_direction_of_max_spread()
    return head["spread_rate"] * 1000 / 60, head["direction"] % 360, head["fireline_intensity"], run


def test_the_moisture_scenarios_are_scott_and_burgans():
    """Scott & Burgan (2005), the moisture scenarios' table: D1 3/4/5 %, D4 12/13/14 %; L1 30/60 %,
    L4 120/150 % (herbaceous/woody)."""
    assert parse_moisture("D1L1").as_tuple == (0.03, 0.04, 0.05, 0.30, 0.60)
    assert parse_moisture("d4l4").as_tuple == (0.12, 0.13, 0.14, 1.20, 1.50)
    assert (
        parse_moisture(
            {"one_hour": 0.05, "ten_hour": 0.06, "hundred_hour": 0.07, "live_herbaceous": 0.9, "live_woody": 1.1}
        ).name
        == "custom"
    )
    for bad in (
        "D5L1",
        "DL",
        "D2 L",
        7,
        {"one_hour": 0.05},
        {"one_hour": 0.0, "ten_hour": 0.06, "hundred_hour": 0.07, "live_herbaceous": 0.9, "live_woody": 1.1},
    ):
        with pytest.raises(InputError, match="fuel_moisture"):
            parse_moisture(bad)


def test_every_model_matches_behaves_point_runs():
    """53 models x 3 moisture scenarios x 3 winds x 2 slopes, head and back rate, azimuth and intensity."""
    rows = [(c, m, w, s) for c in MODELS for m in SCENARIOS for w in WINDS for s in SLOPES]
    for m in SCENARIOS:
        part = [r for r in rows if r[1] == m]
        got = rothermel_rates(
            np.array([r[0] for r in part]),
            np.array([r[3] for r in part]),
            np.full(len(part), 90.0),
            np.array([r[2] for r in part]),
            np.full(len(part), 270.0),
            parse_moisture(m),
        )
        for k, (code, _, ws, slope) in enumerate(part):
            head, az, hfi, run = behave(code, m, ws, slope)
            back = run.run_surface_fire_in_direction_of_interest(az + 180)["spread_rate"] * 1000 / 60
            assert got.hros[k] == pytest.approx(head, rel=1e-9, abs=1e-12), (code, m, ws, slope)
            assert got.bros[k] == pytest.approx(back, rel=1e-9, abs=1e-12), (code, m, ws, slope)
            assert got.hfi[k] == pytest.approx(hfi, rel=1e-9, abs=1e-9), (code, m, ws, slope)
            if head > 0 and head > back * (1 + 1e-9):
                assert got.raz_deg[k] == pytest.approx(az, abs=1e-6), (code, m, ws, slope)


def test_a_west_wind_drives_the_head_east_and_wetter_fuel_spreads_slower():
    """Conventions shared with FBP: WD is where the wind blows from; aspect faces downslope."""
    r = rothermel_rates(
        np.array([102, 102]),
        np.zeros(2),
        np.zeros(2),
        np.array([20.0, 20.0]),
        np.array([270.0, 0.0]),
        parse_moisture("D2L2"),
    )
    assert r.raz_deg[0] == pytest.approx(90.0) and r.raz_deg[1] == pytest.approx(180.0)
    up = rothermel_rates(
        np.array([165]), np.array([60.0]), np.array([180.0]), np.array([0.0]), np.array([0.0]), parse_moisture("D2L2")
    )
    assert up.raz_deg[0] == pytest.approx(0.0, abs=1e-6)  # a south-facing slope: the fire runs north, upslope
    dry, wet = (
        rothermel_rates(
            np.array([188]), np.zeros(1), np.zeros(1), np.array([15.0]), np.array([270.0]), parse_moisture(m)
        ).hros[0]
        for m in ("D1L1", "D4L4")
    )
    assert dry > wet > 0


@pytest.mark.parametrize("code", [102, 122, 145, 165, 188, 203, 4])
def test_the_engines_ellipse_is_behaves_in_every_neighbour_direction(code):
    """The flank rate sqrt(head x back) makes the engine's fitted ellipse Behave's, so the rate toward
    each of the 8 neighbours is Behave's direction-of-interest rate from the ignition point."""
    r = rothermel_rates(
        np.array([code]),
        np.array([30.0]),
        np.array([200.0]),
        np.array([25.0]),
        np.array([250.0]),
        parse_moisture("D2L2"),
    )
    ours = directional_ros(r.hros, r.fros, r.bros, r.raz_deg, NEIGHBOUR_AZIMUTH_DEG)[0]
    _, _, _, run = behave(code, "D2L2", 25.0, 30.0, wd=250.0, aspect=200.0)
    theirs = [
        run.run_surface_fire_in_direction_of_interest(float(az))["spread_rate"] * 1000 / 60
        for az in NEIGHBOUR_AZIMUTH_DEG
    ]
    np.testing.assert_allclose(ours, theirs, rtol=1e-6)


def _sb40_folder(tmp_path, codes: np.ndarray, nodata: int = -9999):
    rows, cols = codes.shape
    d = tmp_path / "sb40"
    d.mkdir()
    hdr = f"ncols {cols}\nnrows {rows}\nxllcorner 0\nyllcorner 0\ncellsize 30\nNODATA_value {nodata}\n"
    (d / "Forest.asc").write_text(hdr + "\n".join(" ".join(str(v) for v in r) for r in codes) + "\n")
    return d


def test_an_sb40_folder_burns_its_burnable_models_only(tmp_path):
    codes = np.full((9, 9), 102)
    codes[:, 6] = 91  # a non-burnable column (NB1, urban)
    codes[0, 0] = -9999  # no fuel data
    lsc = load_instance(_sb40_folder(tmp_path, codes), fuel_system="sb40")
    assert lsc.fuel_system == "sb40" and lsc.burnable.sum() == 81 - 9 - 1
    sim = FireSimulator(lsc, EngineSettings(moisture=parse_moisture("D1L1")))
    state = sim.start([lsc.cell_id(4, 3)], constant_weather(30.0, 270.0))
    for _ in range(6):
        sim.step(state)
    ever = state.ever_ignited()[0]
    assert ever[:, :6].sum() > 20 and not ever[:, 6:].any()  # the fire runs east to the NB1 column and stops


def test_bad_sb40_inputs_are_one_line_errors(tmp_path):
    codes = np.full((4, 4), 102)
    codes[2, 1] = 150  # no such FBFM40 code
    folder = _sb40_folder(tmp_path, codes)
    with pytest.raises(InputError, match=r"fuel code 150 \(first at row 2, col 1\) is not an FBFM40 code"):
        load_instance(folder, fuel_system="sb40")
    with pytest.raises(InputError, match="fuel_system"):
        load_instance(folder, fuel_system="sb-40")
    with pytest.raises(InputError, match="unknown fuel type"):
        generate_patchy(5, 5, np.random.default_rng(0), fuel_types=("GR2", "C-2"), fuel_system="sb40")


@pytest.mark.slow
def test_simulate_and_a_scenario_take_the_fuel_system(tmp_path):
    codes = np.full((12, 12), 122)
    folder = _sb40_folder(tmp_path, codes)
    (folder / "Weather.csv").write_text("WS,WD,FFMC,BUI\n" + "20,270,90,60\n" * 6)
    cli = [
        sys.executable,
        "-m",
        "pyroswarm",
        "simulate",
        "--instance",
        str(folder),
        "--hours",
        "3",
        "--ignition",
        "61",
        "--fuel-system",
        "sb40",
    ]
    ok = subprocess.run(
        [*cli, "--fuel-moisture", "D1L2", "--out", str(tmp_path / "sim")], capture_output=True, text=True
    )
    assert ok.returncode == 0, ok.stderr
    typo = subprocess.run(
        [*cli, "--fuel-moisture", "D1L5", "--out", str(tmp_path / "sim2")], capture_output=True, text=True
    )
    assert typo.returncode == 2 and "D1L1 .. D4L4" in typo.stderr and "Traceback" not in typo.stderr
    assert not (tmp_path / "sim2").exists()
    toml = tmp_path / "s.toml"
    base = (
        f'name = "s"\nhorizon_slots = 3\n[landscape]\ninstance = "{folder.name}"\nfuel_system = "sb40"\n'
        "[weather]\nws_kmh = 20\nwd_deg = 270\n{moisture}[ignition]\nrc = [[6, 6]]\n"
        '[[fleet.bases]]\nname = "b"\nrow = 0\ncol = 0\ndrones = 4\n'
    )
    toml.write_text(
        base.format(
            moisture="fuel_moisture = { one_hour = 0.05, ten_hour = 0.06, hundred_hour = 0.07, "
            "live_herbaceous = 0.9, live_woody = 1.1 }\n"
        )
    )
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "pyroswarm",
            "run",
            "--scenario",
            str(toml),
            "--planner",
            "greedy",
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    again = subprocess.run(
        [
            sys.executable,
            "-m",
            "pyroswarm",
            "run",
            "--scenario",
            str(tmp_path / "run/scenario.toml"),
            "--out",
            str(tmp_path / "run2"),
        ],
        capture_output=True,
        text=True,
    )
    assert again.returncode == 0, again.stderr
    first, second = (json.loads((tmp_path / f / "summary.json").read_text()) for f in ("run", "run2"))
    for key in ("burned_cells", "mission_cost", "moves_m", "drops", "quenched_cells", "sorties"):
        assert first[key] == second[key], key  # the run folder's scenario.toml flies the same episode
    toml.write_text(base.format(moisture='fuel_moisture = "D9L1"\n'))
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "pyroswarm",
            "run",
            "--scenario",
            str(toml),
            "--planner",
            "greedy",
            "--out",
            str(tmp_path / "run3"),
        ],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "weather.fuel_moisture" in bad.stderr, bad.stderr


def test_a_generated_sb40_landscape_runs_the_planners_through_bench(tmp_path):
    """The rest of the pipeline on sb40: a generated Scott & Burgan landscape, bench with the optimizer
    and greedy, both planning and flying it."""
    toml = tmp_path / "gen.toml"
    toml.write_text(
        'name = "gen-sb40"\nhorizon_slots = 3\n[landscape]\ngenerator = "patchy"\nfuel_system = "sb40"\n'
        "rows = 16\ncols = 16\nrelief_m = 60\n[weather]\nws_kmh = 8\nwd_deg = 250\n"
        'fuel_moisture = "D3L3"\n[ignition]\nrc = [[8, 8]]\n'
        '[[fleet.bases]]\nname = "b"\nrow = 1\ncol = 1\ndrones = 5\n'
    )
    out = tmp_path / "bench"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pyroswarm",
            "bench",
            "--scenarios",
            str(toml),
            "--planners",
            "mip-ccro,greedy",
            "--seeds",
            "1",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    import csv

    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert {x["planner"] for x in rows} == {"mip-ccro", "greedy"}
    assert all(x["failed"] == "False" and int(x["burned_cells"]) > 0 for x in rows), rows
    assert int(next(x for x in rows if x["planner"] == "greedy")["drops"]) > 0  # sorties fly and drop on sb40


def test_with_no_wind_on_flat_ground_the_fire_spreads_as_a_circle():
    """H = B = flank: Behave's ellipse is a circle, and the fire leaves its ignition cell in all eight
    directions at that one rate (the fitted ellipse's two axes tie there to rounding)."""
    from pyroswarm.fire.sb40 import focal_ros

    for m in ("D1L1", "D2L2", "D3L3", "D4L4"):
        r = rothermel_rates(np.array([186]), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), parse_moisture(m))
        assert r.hros[0] == pytest.approx(r.bros[0]) and r.hros[0] > 0
        np.testing.assert_allclose(
            focal_ros(r.hros, r.bros, r.raz_deg, NEIGHBOUR_AZIMUTH_DEG)[0], r.hros[0], rtol=1e-12
        )
    codes = np.full((11, 11), 186)
    lsc = generate_patchy(
        11, 11, np.random.default_rng(0), fuel_types=("TL6",), nonfuel_fraction=0.0, cell_size_m=5.0, fuel_system="sb40"
    )
    assert (lsc.fuel == codes.reshape(-1)).all()
    sim = FireSimulator(lsc, EngineSettings(moisture=parse_moisture("D3L3")))
    burned = sim.run([lsc.cell_id(5, 5)], constant_weather(0.0, 0.0), 4)[0, -1]
    assert burned.sum() > 9 and (burned == burned[::-1]).all() and (burned == burned[:, ::-1]).all()
