"""Closed-loop missions: delivery times, flying, the loop's invariants, outputs, CLI, report, bench."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import bundled_scenarios, load_scenario
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import BURNED, BURNING, NONFUEL, QUENCHED, UNBURNED
from pyroswarm.mission.delivery import sample_tau
from pyroswarm.mission.env import MissionEnv, fly
from pyroswarm.mission.episode import SUMMARY_KEYS, TIMING_KEYS, run_episode
from pyroswarm.plan.instance import DeliveryModel
from pyroswarm.plan.planners import PLANNERS
from pyroswarm.plan.result import Sortie


def scenario_file(tmp_path: Path, base: str = "forest20-a", **edits) -> Path:
    """A bundled scenario with some `key = value` lines replaced (key may be section.key for the first
    occurrence after that section's header)."""
    text = bundled_scenarios()[base].read_text()
    for key, value in edits.items():
        section, _, k = key.rpartition("__")
        pattern = rf"(?m)^{re.escape(k)} = .*$"
        if section:
            head = text.index(f"[{section}]")
            text = text[:head] + re.sub(pattern, f"{k} = {value}", text[head:], count=1)
        else:
            text = re.sub(pattern, f"{k} = {value}", text, count=1)
    p = tmp_path / f"{base}-edited.toml"
    p.write_text(text)
    return p


# -- delivery times -----------------------------------------------------------------------------------
@pytest.mark.parametrize("distribution", ["lognormal", "normal"])
def test_sampled_tau_has_the_planners_mean_and_covariance(distribution):
    xy = np.array([[0.0, 0.0], [100.0, 0.0], [250.0, 100.0], [900.0, 900.0]])
    mu, sigma = DeliveryModel(3.0, 0.4, 300.0).moments(xy)
    tau = sample_tau(mu, sigma, np.random.default_rng(5), size=200_000, distribution=distribution)
    assert (tau >= 0).all()
    assert np.allclose(tau.mean(axis=0), mu, rtol=0.01)
    # lognormal: exact moments by the copula correction; normal: truncation at 0 is 4 sd away here
    assert np.allclose(np.cov(tau.T), sigma, atol=0.03 * sigma.max())


def test_tau_drawn_at_a_few_cells_has_the_full_draws_law_there():
    """The draws that score plans take times only where sorties fly: the same mean and covariance
    there as the full draw (and the full draw's own sample of those cells), nan elsewhere."""
    from pyroswarm.mission.delivery import sample_tau_at

    xy = np.array([[0.0, 0.0], [100.0, 0.0], [250.0, 100.0], [900.0, 900.0], [120.0, 60.0]])
    mu, sigma = DeliveryModel(3.0, 0.4, 300.0).moments(xy)
    cells = np.array([0, 2, 4])
    rng = np.random.default_rng(9)
    sub = np.stack([sample_tau_at(mu, sigma, cells, rng) for _ in range(60_000)])
    assert np.isnan(sub[:, [1, 3]]).all() and not np.isnan(sub[:, cells]).any()
    full = sample_tau(mu, sigma, np.random.default_rng(10), size=60_000)[:, cells]
    got = sub[:, cells]
    assert np.allclose(got.mean(axis=0), mu[cells], rtol=0.01)
    assert np.allclose(np.cov(got.T), sigma[np.ix_(cells, cells)], atol=0.03 * sigma.max())
    assert np.allclose(np.cov(got.T), np.cov(full.T), atol=0.04 * sigma.max())
    assert np.isnan(sample_tau_at(mu, sigma, np.array([], dtype=int), rng)).all()


def test_sampled_tau_is_seeded():
    mu, sigma = DeliveryModel().moments(np.array([[0.0, 0.0], [100.0, 0.0]]))
    a = sample_tau(mu, sigma, np.random.default_rng(1))
    b = sample_tau(mu, sigma, np.random.default_rng(1))
    c = sample_tau(mu, sigma, np.random.default_rng(2))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# -- flying one slot (exact small cases) --------------------------------------------------------------
def _inst(tmp_path):
    env = MissionEnv(load_scenario(scenario_file(tmp_path)), surrogate=None)
    obs, _ = env.reset(seed=0)
    return env, obs.instance


def test_fly_times_drops_and_overrun_exactly(tmp_path):
    env, inst = _inst(tmp_path)
    alpha = inst.speed_m_per_min
    l = 0
    j = int(inst.drone_base[l])
    cells = np.flatnonzero(inst.reach[:, j])[:3]
    d = inst.dist_m[cells, j]
    tau = np.full(inst.n_cells, 2.0)
    sorties = [Sortie(l, j, int(c), k) for k, c in enumerate(cells)]
    # ample time: all three drops land, the drone is back at sum(2 d / alpha + tau)
    f = fly(inst, sorties, tau, np.zeros(inst.n_drones))
    drops, flown, zeta, over = f.drops, f.flown, f.zeta, f.overrun
    assert drops[cells].tolist() == [1, 1, 1] and over == 0 and zeta[l] == 0.0
    assert flown[l] == pytest.approx(2 * d.sum())
    # each leg's minutes: out d / alpha, tau over the target, back d / alpha, the next one leaves then
    t = 0.0
    for g, dk in zip(f.legs, d, strict=True):
        assert (g.depart, g.drop, g.back) == pytest.approx((t, t + dk / alpha + 2.0, t + 2 * dk / alpha + 2.0))
        t = g.back
    # start 59 minutes late: the first drop comes after the slot (lost), the rest never start
    busy = np.zeros(inst.n_drones)
    busy[l] = inst.slot_minutes - 1.0
    f = fly(inst, sorties, tau, busy)
    drops, zeta, over, done = f.drops, f.zeta, f.overrun, f.done
    assert drops.sum() == 0 and over == 3 and len(done) == 1 and not done[0][1]
    assert [g.flown for g in f.legs] == [True, False, False] and f.legs[1].depart is None
    assert zeta[l] == pytest.approx(busy[l] + 2 * d[0] / alpha + 2.0 - inst.slot_minutes)
    # the first drop lands just inside the slot, the return runs over: drop counts, overrun carried
    busy[l] = inst.slot_minutes - d[0] / alpha - 2.0
    f = fly(inst, sorties[:1], tau, busy)
    drops, zeta, over = f.drops, f.zeta, f.overrun
    assert drops[cells[0]] == 1 and over == 0 and zeta[l] == pytest.approx(d[0] / alpha)


def test_a_broken_plan_is_an_error_naming_the_sortie(tmp_path):
    env, inst = _inst(tmp_path)
    with pytest.raises(InputError, match="drone 999"):
        env.step([Sortie(999, 0, 0, 0)])
    j = int(inst.drone_base[0])
    with pytest.raises(InputError, match="its home is"):
        env.step([Sortie(0, 1 - j, 0, 0)])
    i = int(np.flatnonzero(inst.usable()[:, 0])[0])
    with pytest.raises(InputError, match="drone 0 has two sorties with order 0"):
        env.step([Sortie(0, j, i, 0), Sortie(0, j, i, 0)])
    blocked = np.flatnonzero(~inst.usable()[:, 0])
    if blocked.size:  # errors name cells as the CLI and the files do: 1-based ids, with row and column
        flat = int(inst.cells[blocked[0]])
        cols = env.world.landscape.cols
        with pytest.raises(InputError, match=rf"cell {flat + 1} \(row {flat // cols}, col {flat % cols}\)"):
            env.step([Sortie(0, j, int(blocked[0]), 0)])


# -- the loop -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("planner", ["mip-ccro", "mip", "greedy", "ga"])
def test_loop_invariants(tmp_path, planner):
    """No battery below zero, no sortie by an unavailable drone or beyond a drone's battery, burned cells
    never unburn, quenched cells stay out, every plan passes the physics check."""
    env = MissionEnv(load_scenario(scenario_file(tmp_path, "forest20-d")))
    obs, _ = env.reset(seed=3)
    plan_fn = PLANNERS[planner]
    if planner == "ga":
        from functools import partial

        from pyroswarm.plan.ga import plan_ga

        plan_fn = partial(plan_ga, generations=15)
    prev = obs.state.cells()[0].copy()
    steps = 0
    while True:
        inst = obs.instance
        res = plan_fn(inst, time_limit=20, gap=1e-3, seed=steps)
        for s in res.sorties:
            assert inst.available[s.drone] and obs.busy_minutes[s.drone] < inst.slot_minutes
        obs, _, term, trunc, info = env.step(res)
        steps += 1
        assert (obs.battery >= 0).all() and (obs.battery <= 1).all()
        now = obs.state.cells()[0]
        assert not ((prev == BURNED) & (now != BURNED)).any()
        assert not ((prev == QUENCHED) & (now != QUENCHED)).any()
        assert not (((prev == BURNING) | (prev == BURNED)) & (now == UNBURNED)).any()
        assert ((now == NONFUEL) == (prev == NONFUEL)).all()
        prev = now.copy()
        if term or trunc:
            break
    assert steps <= env.scenario.general.horizon_slots


def test_enough_drones_put_the_fire_out_in_one_slot(tmp_path):
    p = scenario_file(tmp_path, "sub40-east-wind")  # 3 cells at detection, 12 drones
    ep = run_episode(load_scenario(p), "mip-ccro")
    s = ep.summary
    assert s["extinguished"] and s["rounds"] == 1 and s["burned_cells"] == s["burning_at_detection"]
    assert s["drops"] >= s["burned_cells"] and s["moves_m"] > 0


def test_a_fire_too_big_for_the_fleet_reaches_the_horizon(tmp_path):
    text = scenario_file(tmp_path, "forest20-d", horizon_slots=3, intensity_kw_per_m_per_drop=500).read_text()
    text = re.sub(r"drones = \d+", "drones = 1", text)
    p = tmp_path / "tiny-fleet.toml"
    p.write_text(text)
    ep = run_episode(load_scenario(p), "mip-ccro")
    s = ep.summary
    assert not s["extinguished"] and s["rounds"] is None and s["slots"] == 3 and len(s["status"]) == 3
    assert s["burned_cells"] > s["burning_at_detection"]


@pytest.mark.slow
def test_same_seed_same_summary_apart_from_timings(tmp_path):
    scn = load_scenario(scenario_file(tmp_path, "forest20-c"))
    a = run_episode(scn, "mip-ccro", 5).summary
    b = run_episode(scn, "mip-ccro", 5).summary
    g1 = run_episode(scn, "ga", 5).summary
    g2 = run_episode(scn, "ga", 5).summary
    for x, y in ((a, b), (g1, g2)):
        for k in TIMING_KEYS:
            x.pop(k), y.pop(k)
        assert x == y
    # the seed matters: ROS-CV (the free-burning fire) and delivery times differ
    c = [run_episode(scn, "none", k).summary["burned_cells"] for k in range(6)]
    assert len(set(c)) > 1


def test_user_policy_through_the_env(tmp_path):
    """A policy that bombs each reachable cell once from its nearest drone, via step(list of Sortie)."""
    env = MissionEnv(load_scenario(scenario_file(tmp_path, "forest20-c")))
    obs, info = env.reset(seed=1)
    assert info["burning"] == obs.instance.n_cells > 0
    total = 0.0
    while True:
        inst = obs.instance
        usable = inst.usable()
        sorties, used = [], set()
        for i in range(inst.n_cells):
            for l in np.flatnonzero(usable[i]):
                if l not in used:
                    sorties.append(Sortie(int(l), int(inst.drone_base[l]), i, 0))
                    used.add(l)
                    break
        before = env.burn_cost()
        obs, reward, term, trunc, info = env.step(sorties)
        o, w = info["outcome"], env.scenario.objective
        # the reward is minus the slot's realised cost, from what the outcome says happened
        cost = w.burn * (info["burn_cost"] - before) + w.base * o.bases_active + w.move * o.distance_m
        assert reward == pytest.approx(-cost) and o.status == "external"
        assert o.sorties_planned == len(sorties) and o.distance_m > 0
        total += reward
        if term or trunc:
            break
    assert total < 0
    with pytest.raises(InputError, match="reset"):
        env.step([])


# -- CLI, outputs, report -----------------------------------------------------------------------------
def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


class _Table(HTMLParser):
    def __init__(self):
        super().__init__()
        self.rows, self._cell, self._in, self.img = [], None, False, {}

    def handle_starttag(self, tag, attrs):
        if tag == "table" and dict(attrs).get("id") == "summary":
            self._in = True
        if self._in and tag == "tr":
            self.rows.append([])
        if self._in and tag in ("th", "td"):
            self._cell = ""
        if tag == "img":
            self.img = dict(attrs)

    def handle_endtag(self, tag):
        if tag == "table":
            self._in = False
        if self._in and tag in ("th", "td") and self._cell is not None:
            self.rows[-1].append(self._cell.strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


@pytest.mark.slow
def test_run_cli_writes_the_run_folder_and_the_report_reads_back(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["run", "--scenario", "forest20-c", "--planner", "mip-ccro", "--seed", "2", "--grids", "--out", str(out)])
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert set(SUMMARY_KEYS) <= set(summary) and summary["seed"] == 2 and summary["planner"] == "mip-ccro"
    rows = list(csv.DictReader((out / "slots.csv").open()))
    assert len(rows) == summary["slots"] == len(summary["solve_time_s"])
    assert sum(int(r["drops"]) for r in rows) == summary["drops"]
    # inside a mission the engine check follows the model, which is then solved to CHECKED_GAP
    from pyroswarm.plan.planners import CHECKED_GAP

    assert all(r["gap"] == "" or 0 <= float(r["gap"]) <= CHECKED_GAP + 1e-9 for r in rows if r["status"] == "optimal")
    assert (out / "episode.gif").read_bytes()[:6] == b"GIF89a"
    from pyroswarm.fire.io import read_forest_grid

    grids = sorted((out / "Grids" / "Grids1").glob("ForestGrid*.csv"))
    assert len(grids) == summary["slots"] + 1  # each observation, then the end
    assert read_forest_grid(grids[-1]).sum() == summary["burned_cells"]
    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(
            [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={profile}",
                "--dump-dom",
                (out / "report.html").as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        ).stdout
        shot = tmp_path / "report.png"
        subprocess.run(
            [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={profile}",
                "--window-size=1000,2600",
                f"--screenshot={shot}",
                (out / "report.html").as_uri(),
            ],
            capture_output=True,
            timeout=120,
        )
    from PIL import Image

    with Image.open(shot) as im:  # the page rendered: a full-size screenshot, not a blank one
        assert im.size == (1000, 2600)
        colours = im.convert("RGB").resize((100, 260)).getcolors(maxcolors=100_000)
        assert colours is not None and len(colours) > 50
    t = _Table()
    t.feed(dom)
    table = {r[0]: r[1] for r in t.rows if len(r) == 3}  # key, value, what it means (with its unit)
    assert table["scenario"] == "forest20-c" and table["planner"] == "mip-ccro" and table["seed"] == "2"
    assert table["burned_cells"] == str(summary["burned_cells"]) and table["drops"] == str(summary["drops"])
    assert table["extinguished"] == str(summary["extinguished"])
    assert float(table["moves"]) == pytest.approx(summary["moves"], abs=0.01)
    assert int(t.img.get("data-decoded-width", 0)) > 0  # the browser decoded the embedded animation
    assert dom.count("<svg") >= 3 and 'id="decisions"' in dom  # the charts and the per-slot decisions


def test_run_list_shows_every_bundled_scenario(capsys):
    assert main(["run", "--list"]) == 0
    out = capsys.readouterr().out
    names = set(bundled_scenarios())
    assert {"forest20-a", "forest20-b", "forest20-c", "forest20-d"} <= names and len(names) >= 6
    assert all(n[:12] in out for n in names)
    # each with what its file says it is for: the first words of its leading comment
    from pyroswarm.cli import _about

    for path in bundled_scenarios().values():
        about = _about(path)
        assert about and about.split()[0] in out and "#" not in about


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (dict(horizon_slots=None), None),
        (dict(risk='"low"'), "safety.risk: expected a number, got str 'low'"),
        (dict(ros_cv=-1), "spread.ros_cv: expected a number in [0, 5], got -1"),
    ],
)
def test_run_cli_bad_scenarios_exit_2_with_one_line(tmp_path, capsys, edit, fragment):
    if fragment is None:  # unknown key with a did-you-mean
        text = bundled_scenarios()["forest20-a"].read_text().replace("horizon_slots", "horizon_slot")
        p = tmp_path / "bad.toml"
        p.write_text(text)
        fragment = "did you mean 'horizon_slots'"
    else:
        p = scenario_file(tmp_path, **edit)
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("earlier result")
    from pyroswarm.outputs import write_manifest

    write_manifest(out)  # an earlier result of pyroswarm's own
    code = main(["run", "--scenario", str(p), "--planner", "greedy", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and err.count("\n") == 1 and str(p) in err
    assert (out / "keep.txt").read_text() == "earlier result"  # nothing already written is lost


def test_run_cli_base_off_grid_and_nonfuel_ignition(tmp_path, capsys):
    p = scenario_file(tmp_path, "forest20-a", row=25)
    assert main(["run", "--scenario", str(p), "--planner", "none"]) == 2
    assert "off the 20x20 grid" in capsys.readouterr().err
    nonfuel = int(np.flatnonzero(~MissionEnv("forest20-a", surrogate=None).world.landscape.burnable)[0]) + 1
    p = scenario_file(tmp_path, "forest20-a", cells=f"[{nonfuel}]")
    assert main(["run", "--scenario", str(p), "--planner", "none"]) == 2
    assert "non-fuel" in capsys.readouterr().err


def test_demo_prints_the_table_against_none(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "pyroswarm", "demo", "--out", str(tmp_path / "demo")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "mip-ccro" in r.stdout and "none" in r.stdout and "saved" in r.stdout
    assert (tmp_path / "demo" / "report.html").exists()


# -- bench --------------------------------------------------------------------------------------------
def test_confidence_intervals_against_textbook_values():
    from scipy import stats

    from pyroswarm.mission.bench import mean_ci, t975, wilson

    for df in range(1, 31):  # the table against an outside reference, to its 3 decimals
        assert t975(df) == pytest.approx(stats.t.ppf(0.975, df), abs=6e-4), df
    assert abs(t975(100) - stats.t.ppf(0.975, 100)) < 0.03  # the normal's 1.96 past 30: within 2 %
    m, h = mean_ci([1.0, 2.0, 3.0, 4.0])  # sd 1.291, n 4: 3.182 * 1.291 / 2
    assert m == 2.5 and h == pytest.approx(3.182 * np.std([1, 2, 3, 4], ddof=1) / 2)
    assert mean_ci([None, None]) is None and mean_ci([5.0]) == (5.0, None)
    p, lo, hi = wilson(0, 10)
    assert p == 0 and lo == 0 and hi == pytest.approx(0.2775, abs=1e-4)
    p, lo, hi = wilson(5, 10)
    assert (lo, hi) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))


def test_bench_writes_csv_and_table(tmp_path, capsys):
    out = tmp_path / "bench"
    code = main(
        [
            "bench",
            "--scenarios",
            "forest20-c",
            "--planners",
            "greedy,none",
            "--seeds",
            "2",
            "--workers",
            "2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [(r["planner"], r["seed"]) for r in rows] == [("greedy", "0"), ("greedy", "1"), ("none", "0"), ("none", "1")]
    md = (out / "table1.md").read_text()
    assert "| forest20-c | greedy |" in md and "| forest20-c | none |" in md and "0% (0%–66%)" in md
    summ = {r["planner"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert set(summ) == {"greedy", "none"} and summ["none"]["contained"] == "0" and summ["none"]["episodes"] == "2"
    burn = [float(r["burn_cost"]) for r in rows if r["planner"] == "greedy"]
    assert float(summ["greedy"]["burn_cost_mean"]) == pytest.approx(sum(burn) / 2)
    assert summ["greedy"]["rounds_n"] == "2" and summ["none"]["rounds_n"] == "0"  # never extinguished: no rounds
    page = (out / "report.html").read_text()
    assert page.count("<svg") == 5 and "pyroswarm bench --scenarios forest20-c" in page and "--time-limit" in page
    assert md in capsys.readouterr().out


def test_reduced_frames_keep_the_most_urgent_state():
    from pyroswarm.report.animation import reduce_states

    s = np.full((1, 5, 7), UNBURNED, dtype=np.uint8)
    s[0, 0, 0], s[0, 1, 1] = BURNED, BURNING  # one 3x3 block: burning wins over burned and unburned
    s[0, 0, 3:6] = NONFUEL  # the next block: unburned wins over non-fuel
    s[0, 4, 6] = QUENCHED  # the corner block, mostly padding: its one cell shows
    r = reduce_states(s, 3)
    assert r.shape == (1, 2, 3)
    assert r[0, 0, 0] == BURNING and r[0, 0, 1] == UNBURNED and r[0, 1, 2] == QUENCHED
    assert np.array_equal(reduce_states(s, 1), s)


def test_episode_frames_frame_the_fire_on_a_big_landscape():
    """A 2000x2000 landscape with a small fire far from the edges: the frames crop to the fire and
    the bases, fit the size asked for, and show the burning cell."""
    from types import SimpleNamespace

    from pyroswarm.report.animation import STATE_COLOURS
    from pyroswarm.report.episode import episode_frames

    frames = np.full((2, 2000, 2000), UNBURNED, dtype=np.uint8)
    frames[:, 1000:1010, 1200:1230] = BURNED
    frames[1, 1005, 1215] = BURNING
    ep = SimpleNamespace(frames=frames, base_rc=np.array([[990, 1190]]), slots=[], scenario=None)
    out = episode_frames(ep, max_px=480)
    assert out.shape[0] == 2 and max(out.shape[1:3]) <= 480 + 46  # the frame, its stamp and its colour key
    assert out.shape[1] < out.shape[2]  # the fire's window is wider than tall, as the fire is
    assert (out[1] == STATE_COLOURS[BURNING]).all(axis=-1).any()
    big = np.full((2, 3000, 3000), UNBURNED, dtype=np.uint8)
    big[:, 0, 0] = BURNED
    big[:, 2999, 2999] = BURNING  # a fire spanning the grid: reduced, not cropped
    out = episode_frames(
        SimpleNamespace(frames=big, base_rc=np.zeros((0, 2), int), slots=[], scenario=None), max_px=480
    )
    assert max(out.shape[1:3]) <= 480 + 46 and (out[1] == STATE_COLOURS[BURNING]).all(axis=-1).any()
