"""The spread engine: Cell2Fire's reference runs, message rates, and physical properties."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.errors import InputError
from pyroswarm.fire import (
    BURNED,
    BURNING,
    NONFUEL,
    QUENCHED,
    UNBURNED,
    EngineSettings,
    FireSimulator,
    constant_weather,
    homogeneous,
    load_instance,
    read_weather,
)
from pyroswarm.fire.compare import hourly_iou
from pyroswarm.fire.engine import NEIGHBOURS, directional_ros, fit_fire_ellipse
from pyroswarm.fire.generate import generate_patchy

REFERENCE = Path(__file__).parent / "data" / "cell2fire-reference"
IOU_FLOOR = 0.99  # measured: 1.0 for every hour of all 40 runs (benchmarks/bench_fire_fidelity.py)


def _reference_run(ref, name):
    lsc = load_instance(name)
    weathers = [read_weather(lsc.resolve(str(w))) for w in ref["weather_file"]]
    frames = FireSimulator(lsc).run([int(c) for c in ref["ignition_cell"]], weathers, 8)
    return lsc, weathers, frames


@pytest.mark.parametrize("name", ["Sub20x20", "Sub40x40"])
def test_reference_runs_floor(reference, name):
    _, _, frames = _reference_run(reference[name], name)
    iou = hourly_iou(frames, reference[name]["grids"].astype(bool))
    assert iou["burned"][:, -1].mean() >= IOU_FLOOR
    assert iou["new"].mean() >= IOU_FLOOR


@pytest.mark.parametrize("name", ["Sub20x20", "Sub40x40"])
def test_reference_runs_are_reproduced_exactly(reference, name):
    """What the README claims: every hourly grid of every run of the real binary, cell for cell."""
    _, _, frames = _reference_run(reference[name], name)
    want = reference[name]["grids"].astype(bool)
    assert frames.shape == want.shape
    differ = np.argwhere(frames != want)
    assert differ.size == 0, f"{len(differ)} cells differ, first (run, hour, row, col) {differ[0].tolist()}"


@pytest.mark.parametrize("name", ["Sub20x20", "Sub40x40"])
def test_message_rates_match_cell2fire(reference, name):
    """Each of Cell2Fire's messages carries the sender's ROS toward the receiver: ours is the same."""
    lsc = load_instance(name)
    ref = reference[name]
    sim = FireSimulator(lsc)
    cache = {}
    n = 0
    with (REFERENCE / f"messages_{name}_first20.csv").open() as fh:
        for row in csv.DictReader(fh):
            i, p = int(row["sim"]), int(row["period"])
            key = (i, p)
            if key not in cache:
                cache[key] = sim.rates(read_weather(lsc.resolve(str(ref["weather_file"][i]))), p)["ros_dir"]
            (r0, c0), (r1, c1) = lsc.rc(int(row["from_cell"])), lsc.rc(int(row["to_cell"]))
            k = NEIGHBOURS.index((r1 - r0, c1 - c0))
            assert cache[key][k, r0, c0] == pytest.approx(float(row["ros_m_per_min"]), rel=1e-4, abs=2e-5)
            n += 1
    assert n > 1800


M1_REFERENCE = Path(__file__).parent / "data" / "cell2fire-reference-m1"  # see its SOURCE.md


@pytest.mark.parametrize(
    ("name", "drop"),
    [
        pytest.param("dogrib-m1", (), id="dogrib-grids-only"),
        pytest.param("gnp-fire2-m1", (), id="gnp-fire2-data-csv"),
        pytest.param("gnp-fire2-m1", ("Data.csv",), id="gnp-fire2-grids-only"),
    ],
)
def test_mixedwood_reference_runs_are_identical(tmp_path, name, drop):
    """Real M-1 landscapes: every hourly grid of the binary's 16 runs, with a lookup name without
    '(NN PC)' and an empty pc field read as 0 % conifer; at 50 % the same runs differ."""
    import shutil
    from dataclasses import replace

    folder = M1_REFERENCE / name
    if drop:
        folder = tmp_path / name
        shutil.copytree(M1_REFERENCE / name, folder)
        for f in drop:
            (folder / f).unlink()
    with np.load(M1_REFERENCE / f"c2f_{name}_cv0.npz") as d:
        ref = {k: d[k] for k in d.files}
    lsc = load_instance(folder)
    m1 = lsc.fuel == 10
    assert m1.sum() > 50 and not lsc.pc_pct[m1].any()
    ign = [int(c) for c in ref["ignition_cell"]]
    weather = read_weather(lsc.resolve(str(ref["weather_file"][0])))
    grids = ref["grids"].astype(bool)
    frames = FireSimulator(lsc).run(ign, weather, 8)
    differ = [i for i in range(len(ign)) if not np.array_equal(frames[i], grids[i])]
    assert differ == []
    assert grids[:, -1].reshape(len(ign), -1)[:, m1].sum() > 100  # the fires did run through M-1 cells
    half = replace(lsc, pc_pct=np.where(m1, 50.0, lsc.pc_pct), _classes={})
    frames50 = FireSimulator(half).run(ign, weather, 8)
    assert sum(not np.array_equal(frames50[i], grids[i]) for i in range(len(ign))) >= len(ign) // 2


def test_ellipse_fit_is_exact_when_flank_squared_is_head_times_back():
    h, b = np.array([10.0, 3.0]), np.array([1.0, 0.75])
    f = np.sqrt(h * b)
    a_fit, b_fit = fit_fire_ellipse(h, f, b)
    assert np.allclose(a_fit, (h + b) / 2) and np.allclose(b_fit, f)
    r = directional_ros(h, f, b, np.array([30.0, 200.0]), np.array([0.0, 30.0, 200.0, 210.0, 20.0]))
    assert r[0, 1] == pytest.approx(10.0) and r[0, 3] == pytest.approx(1.0)  # head and back rates
    assert r[1, 2] == pytest.approx(3.0) and r[1, 4] == pytest.approx(0.75)


def test_burned_never_unburns_and_nonfuel_never_burns():
    lsc = generate_patchy(50, 50, np.random.default_rng(5), nonfuel_fraction=0.15, relief_m=80)
    sim = FireSimulator(lsc)
    rng = np.random.default_rng(1)
    ign = [int(c) + 1 for c in rng.choice(np.flatnonzero(lsc.burnable), size=16, replace=False)]
    weathers = [
        constant_weather(ws, wd) for ws, wd in zip(rng.uniform(0, 40, 16), rng.uniform(0, 360, 16), strict=True)
    ]
    states = sim.run_states(ign, weathers, 24)
    burned = (states == BURNING) | (states == BURNED)
    assert (burned[:, 1:] >= burned[:, :-1]).all()
    out = states == BURNED
    assert (out[:, 1:] >= out[:, :-1]).all()  # burned out stays burned out
    nf = ~lsc.burnable.reshape(50, 50)
    assert (states[:, :, nf] == NONFUEL).all() and not (states[:, :, ~nf] == NONFUEL).any()
    assert burned[:, -1].sum() > 16 * 20  # the fires did spread


def test_front_moves_at_most_one_cell_per_period():
    lsc = homogeneous(41, 41, "O-1a")
    frames = FireSimulator(lsc).run([lsc.cell_id(20, 20)], constant_weather(50, 270, 95, 100), 12)
    rr, cc = np.mgrid[0:41, 0:41]
    cheb = np.maximum(abs(rr - 20), abs(cc - 20))
    for t in range(13):
        assert not (frames[0, t] & (cheb > t)).any()
    assert frames[0, 12, 20, 32]  # with a strong wind the head does run a cell an hour


def test_downwind_spreads_farther_than_upwind():
    lsc = homogeneous(61, 61, "C-2")
    for wd, head in ((270.0, (0, 1)), (0.0, (1, 0)), (135.0, (-1, -1))):
        frames = FireSimulator(lsc).run([lsc.cell_id(30, 30)], constant_weather(25, wd), 20)
        rr, cc = np.nonzero(frames[0, -1])
        along = (rr - 30) * head[0] + (cc - 30) * head[1]
        assert along.max() > 2 * max(1, -along.min()), wd


def test_zero_wind_flat_is_symmetric():
    lsc = homogeneous(31, 31, "C-3")
    g = FireSimulator(lsc).run([lsc.cell_id(15, 15)], constant_weather(0, 0), 10)[0, -1]
    assert np.array_equal(g, g[::-1]) and np.array_equal(g, g[:, ::-1]) and np.array_equal(g, g.T)


def test_batch_equals_single_runs():
    lsc = load_instance("Sub20x20")
    ws = [read_weather(lsc.resolve(f"Weathers/Weather{k}.csv")) for k in (3, 50, 99)]
    ign = [int(c) + 1 for c in np.flatnonzero(lsc.burnable)[[10, 100, 200]]]
    sim = FireSimulator(lsc)
    batch = sim.run(ign, ws, 8)
    for k in range(3):
        assert np.array_equal(batch[k], FireSimulator(lsc).run([ign[k]], ws[k], 8)[0])


def test_seeded_ros_noise():
    lsc = homogeneous(40, 40, "C-2")
    sim = FireSimulator(lsc, EngineSettings(ros_cv=0.8))
    w = constant_weather(12, 250)
    a = sim.run([820] * 6, w, 8, seeds=[1, 2, 3, 4, 5, 6])
    b = sim.run([820] * 6, w, 8, seeds=[1, 2, 3, 4, 5, 6])
    assert np.array_equal(a, b)
    sizes = a[:, -1].reshape(6, -1).sum(1)
    assert len(set(sizes.tolist())) > 1
    base = FireSimulator(lsc).run([820], w, 8)[0, -1].sum()
    assert (sizes >= base).all()  # Cell2Fire's factor 1 + cv |Z| never slows a fire


def test_quenched_cells_stop_spreading():
    lsc = homogeneous(21, 21, "C-2")
    sim = FireSimulator(lsc)
    state = sim.start([lsc.cell_id(10, 10)] * 2, constant_weather(20, 270))
    for _ in range(3):
        sim.step(state)
    burning = state.burning()
    assert burning[0].sum() > 1
    mask = np.zeros_like(burning)
    mask[0] = burning[0]
    assert sim.quench(state, mask) == burning[0].sum()
    assert not state.burning()[0].any() and (state.cells()[0][burning[0]] == QUENCHED).all()
    before = state.burned_or_burning()[0].copy()
    for _ in range(5):
        sim.step(state)
    assert np.array_equal(state.burned_or_burning()[0], before)  # nothing more burns in sim 0
    assert state.burned_or_burning()[1].sum() > before.sum()  # sim 1 went on
    assert (state.intensity()[1][state.burning()[1]] > 0).all()
    assert (state.intensity()[0] == 0).all()


def test_ignition_cell_burns_out_when_it_cannot_spread():
    lsc = homogeneous(5, 5, "C-2")
    w = constant_weather(0, 0, ffmc=30, bui=5)  # wet: ROS below 0.1 m/min
    states = FireSimulator(lsc).run_states([13], w, 3)
    assert states[0, 0, 2, 2] == BURNING and states[0, 1, 2, 2] == BURNED
    assert (states[0, -1] == UNBURNED).sum() == 24


def test_weather_rows_run_out():
    lsc = load_instance("Sub40x40")
    w = read_weather(lsc.resolve("Weather.csv"))
    assert w.n_rows == 7
    FireSimulator(lsc).run([1065], w, 7)
    with pytest.raises(InputError, match="has 7 hourly rows, which cover 7 h of fire"):
        FireSimulator(lsc).run([1065], w, 8)
    held = read_weather(lsc.resolve("Weather.csv"), hold_last=True)
    assert FireSimulator(lsc).run([1065], held, 10).shape == (1, 11, 40, 40)


def _general_direct_fit(h, fl, b):
    """Halir-Flusser direct least-squares fit with all six conic parameters (3x3 eigenproblem)."""
    a0 = (h + b) / 2
    x = np.array([0, b, b, a0, a0, h + b])
    y = np.array([0, fl * fl / a0, -fl * fl / a0, fl, -fl, 0])
    d1 = np.c_[x * x, x * y, y * y]
    d2 = np.c_[x, y, np.ones(6)]
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    t = -np.linalg.solve(s3, s2.T)
    m = s1 + s2 @ t
    vals, vecs = np.linalg.eig(np.array([m[2] / 2, -m[1], m[0] / 2]))
    vecs = np.real(vecs)
    a1 = vecs[:, (4 * vecs[0] * vecs[2] - vecs[1] ** 2) > 0][:, 0]
    ca, cb, cc = a1
    cd, ce, cf = t @ a1
    assert abs(cb) < 1e-9 * abs(ca) and abs(ce) < 1e-9 * max(abs(cd), 1)  # symmetric: no xy, no y term
    x0 = -cd / (2 * ca)
    g = ca * x0 * x0 - cf
    return np.sqrt(g / ca), np.sqrt(g / cc)


def test_closed_form_ellipse_fit_equals_general_fit():
    rng = np.random.default_rng(7)
    h = rng.uniform(0.2, 60, 300)
    b = h * rng.uniform(0.005, 1.0, 300)
    fl = (h + b) / (2 * rng.uniform(1.0, 9.7, 300))
    a_cf, b_cf = fit_fire_ellipse(h, fl, b)
    for k in range(300):
        a_g, b_g = _general_direct_fit(h[k], fl[k], b[k])
        assert a_cf[k] == pytest.approx(a_g, rel=1e-9) and b_cf[k] == pytest.approx(b_g, rel=1e-9)


# -- real Cell2Fire --grids folders -------------------------------------------------------------------
RAW = REFERENCE / "raw-grids"  # the binary's untouched --grids output for the first three Sub40x40 runs


def test_a_real_cell2fire_grids_folder_reads_with_its_numbering(reference):
    """Read with numbering="cell2fire", ForestGrid00 is hour 0 and ForestGridK hour K + 1: the frames
    are the reference runs' hours 0, 2, ..., 8."""
    from pyroswarm.data.grids import read_run_frames

    grids = reference["Sub40x40"]["grids"].astype(bool)
    for k in range(3):
        frames, hours = read_run_frames(RAW / f"sim{k}" / "Grids", 1, (40, 40), "cell2fire")
        assert hours.tolist() == [0, 2, 3, 4, 5, 6, 7, 8]
        assert np.array_equal(frames, grids[k, hours])


def test_simulate_writes_byte_identical_cell2fire_grids(tmp_path, reference):
    """The engine's runs, written with --grid-numbering cell2fire, are the binary's files byte for byte."""
    from pyroswarm.cli import main

    ref = reference["Sub40x40"]
    for k in range(3):
        out = tmp_path / f"sim{k}"
        code = main(
            [
                "simulate",
                "--instance",
                "Sub40x40",
                "--hours",
                "8",
                "--ignition",
                str(int(ref["ignition_cell"][k])),
                "--weather",
                str(ref["weather_file"][k]),
                "--grid-numbering",
                "cell2fire",
                "--out",
                str(out),
            ]
        )
        assert code == 0
        ours = sorted((out / "Grids" / "Grids1").glob("*.csv"))
        theirs = sorted((RAW / f"sim{k}" / "Grids" / "Grids1").glob("*.csv"))
        assert [p.name for p in ours] == [p.name for p in theirs] and len(ours) == 8
        for a, b in zip(ours, theirs, strict=True):
            assert a.read_bytes() == b.read_bytes(), a.name


def test_final_grid_is_the_binarys_final_grid_file(tmp_path, reference):
    """--final-grid with the binary's numbering adds ForestGrid08, the final state, byte for byte as the
    binary's --final-grid writes it; the hourly files stay as they were."""
    from pyroswarm.cli import main

    ref = reference["Sub40x40"]
    out = tmp_path / "sim0"
    assert (
        main(
            [
                "simulate",
                "--instance",
                "Sub40x40",
                "--hours",
                "8",
                "--ignition",
                str(int(ref["ignition_cell"][0])),
                "--weather",
                str(ref["weather_file"][0]),
                "--grid-numbering",
                "cell2fire",
                "--final-grid",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    ours = sorted(p.name for p in (out / "Grids" / "Grids1").glob("*.csv"))
    assert ours == [f"ForestGrid{n:02d}.csv" for n in range(9)]
    final = REFERENCE / "raw-grids-final" / "sim0" / "Grids" / "Grids1" / "ForestGrid08.csv"
    assert (out / "Grids" / "Grids1" / "ForestGrid08.csv").read_bytes() == final.read_bytes()
    for name in ours[:-1]:
        assert (out / "Grids" / "Grids1" / name).read_bytes() == (RAW / "sim0" / "Grids" / "Grids1" / name).read_bytes()


def test_final_grid_adds_nothing_with_hours_numbering(tmp_path):
    from pyroswarm.fire.io import grid_file_numbers

    assert grid_file_numbers(3, "hours", final=True) == grid_file_numbers(3, "hours")
    assert grid_file_numbers(1, "cell2fire", final=True) == [(0, 0), (1, 1)]
    assert grid_file_numbers(0, "cell2fire", final=True) == [(0, 0)]
