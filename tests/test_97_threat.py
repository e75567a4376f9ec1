"""`greedy-threat`: the fire's arrival times (by hand, by exhaustive relaxation, against the engine),
the threat each burning cell carries, the order it serves cells in, valid plans on bundled slots, and
the planner through `plan`, `run`, `bench` and the Gymnasium policy."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import load_scenario
from pyroswarm.fire import EngineSettings, FireSimulator, generate_patchy
from pyroswarm.fire.engine import NEIGHBOUR_DISTANCE, NEIGHBOURS
from pyroswarm.fire.weather import constant_weather
from pyroswarm.mission.world import build_world, ignite, slot_instance
from pyroswarm.plan.instance import DeliveryModel, build_instance
from pyroswarm.plan.local import fits
from pyroswarm.plan.planners import PLANNERS, plan_greedy, solve
from pyroswarm.plan.result import Status
from pyroswarm.plan.threat import arrival, fire_arrival, fire_threat, plan_greedy_threat, proxy_threat, threat_order
from pyroswarm.plan.validate import check_plan

L = 60.0  # fire period, minutes
CELL = 100.0  # metres


def _relaxed(ros_dir, sends, ignites, source, progress, hops_max=40):
    """Periods to every cell from one source: the minimum over every walk of up to `hops_max` hops of
    the summed whole periods per hop, by repeated relaxation over all 8 directions (no priority
    queue, no shortest-path library)."""
    rows, cols = sends.shape
    best = np.full((rows, cols), np.inf)
    best[source] = 0.0
    for _ in range(hops_max):
        new = best.copy()
        for a_r in range(rows):
            for a_c in range(cols):
                if not np.isfinite(best[a_r, a_c]) or not sends[a_r, a_c]:
                    continue
                if (a_r, a_c) != source and not ignites[a_r, a_c]:
                    continue
                for k, (dr, dc) in enumerate(NEIGHBOURS):
                    b_r, b_c = a_r + dr, a_c + dc
                    if not (0 <= b_r < rows and 0 <= b_c < cols) or not ignites[b_r, b_c]:
                        continue
                    left = NEIGHBOUR_DISTANCE[k] * CELL - (progress[k] if (a_r, a_c) == source else 0.0)
                    ros = ros_dir[k, a_r, a_c]
                    if ros <= 0:
                        continue
                    n = 1
                    while n * ros * L < left:  # the engine's progress: ROS x period added each period
                        n += 1
                    new[b_r, b_c] = min(new[b_r, b_c], best[a_r, a_c] + n)
        if np.array_equal(new, best):
            break
        best = new
    best[source] = np.inf
    return best


@pytest.mark.parametrize(
    "ros, edge, diag",
    [
        pytest.param(2.5, 1, 1, id="every-hop-one-period"),
        pytest.param(2.0, 1, 2, id="diagonal-two-periods"),
        pytest.param(CELL / L / 2.5, 3, 4, id="slow-3-and-4"),
        pytest.param(CELL / L / 4.0, 4, 6, id="slow-4-and-6"),
    ],
)
@pytest.mark.parametrize("source", [pytest.param((0, 0), id="corner"), pytest.param((1, 2), id="inner")])
def test_arrival_on_a_uniform_4x4_is_the_octile_count_by_hand(ros, edge, diag, source):
    """Uniform ROS r: an edge hop takes ceil(100 / 60r) periods, a diagonal ceil(141.4 / 60r), so the
    arrival is edge x (max - min) + diag x min of the row and column offsets (diag <= 2 edge)."""
    ros_dir = np.full((8, 4, 4), ros)
    ones = np.ones((4, 4), dtype=bool)
    ignites = ones.copy()
    ignites[source] = False
    minutes, root = arrival(ros_dir, ones, ignites, np.array([source]), CELL, L, periods=40)
    r, c = np.mgrid[0:4, 0:4]
    dr, dc = np.abs(r - source[0]), np.abs(c - source[1])
    hand = edge * (np.maximum(dr, dc) - np.minimum(dr, dc)) + diag * np.minimum(dr, dc)
    hand = np.where((dr == 0) & (dc == 0), np.inf, hand * L)
    np.testing.assert_array_equal(minutes, hand)
    assert (root[np.isfinite(hand)] == 0).all() and root[source] == -1


@pytest.mark.parametrize("seed", range(4))
def test_arrival_is_the_exhaustive_relaxation_with_wind_rock_and_progress(seed):
    rng = np.random.default_rng(seed)
    ros_dir = rng.uniform(0.2, 3.0, size=(8, 4, 4))
    sends = rng.random((4, 4)) < 0.85
    ignites = rng.random((4, 4)) < 0.85
    src = [(0, 1), (3, 3)]
    for s in src:
        sends[s], ignites[s] = True, False
    progress = rng.uniform(0.0, 90.0, size=(2, 8))
    minutes, root = arrival(ros_dir, sends, ignites, np.array(src), CELL, L, progress=progress, periods=40)
    each = np.stack([_relaxed(ros_dir, sends, ignites, s, progress[k]) for k, s in enumerate(src)])
    first = each.min(axis=0)
    np.testing.assert_array_equal(minutes, first * L)
    clear = np.isfinite(first) & (each[0] != each[1])  # one fire strictly first
    np.testing.assert_array_equal(root[clear], np.argmin(each, axis=0)[clear])
    assert (root[~np.isfinite(first)] == -1).all()


@pytest.mark.parametrize("periods", [pytest.param(1, id="1"), pytest.param(3, id="3")])
def test_arrival_stops_at_the_horizon(periods):
    ros_dir = np.full((8, 6, 6), 2.5)
    ones = np.ones((6, 6), dtype=bool)
    ignites = ones.copy()
    ignites[0, 0] = False
    minutes, _ = arrival(ros_dir, ones, ignites, np.array([(0, 0)]), CELL, L, periods=periods)
    r, c = np.mgrid[0:6, 0:6]
    cheb = np.maximum(r, c)
    np.testing.assert_array_equal(np.isfinite(minutes), (cheb >= 1) & (cheb <= periods))


@pytest.mark.parametrize("name", ["forest20-a", "forest20-b", "forest20-c", "forest20-d"])
def test_arrival_is_the_period_the_engine_ignites_each_cell(name):
    """At constant weather and without ROS noise, the engine left alone ignites every cell in the
    period the shortest path says, no earlier and no later (the first hop counting the progress the
    burning cells have made)."""
    w = build_world(load_scenario(name))
    sim = FireSimulator(w.landscape, EngineSettings(period_minutes=L))
    state = sim.start([list(w.ignitions)], w.weather)
    for _ in range(2):
        sim.step(state)
    minutes, root = fire_arrival(sim, state)
    p0, later = state.period, state.take([0])
    for _ in range(12):
        sim.step(later)
    ig = later.ignited_at[0, 1:-1, 1:-1]
    engine = np.where(ig > p0, (ig - p0) * L, np.inf)
    assert np.isfinite(engine).sum() > 20
    np.testing.assert_array_equal(minutes, engine)
    assert ((root >= 0) == np.isfinite(minutes)).all()


def _two_fires(wd_deg: float, base_rc: tuple[int, int], value_block: float = 20.0):
    """Fire A at (3, 3) just west of a block worth `value_block` a cell (rows 0-7, cols 5-10), fire B
    at (8, 14) east of it, on uniform C-2 under a 20 km/h wind from wd_deg; one drone with battery
    for one sortie, to either fire, at base_rc. Returns (instance, index of A, index of B)."""
    lsc = generate_patchy(12, 24, np.random.default_rng(0), fuel_types=("C-2",), nonfuel_fraction=0.0)
    value = np.ones(12 * 24)
    value.reshape(12, 24)[0:8, 5:11] = value_block
    lsc = replace(lsc, value=value)
    sim = FireSimulator(lsc, EngineSettings(period_minutes=L))
    state = sim.start([[lsc.cell_id(3, 3), lsc.cell_id(8, 14)]], constant_weather(20.0, wd_deg))
    threat = fire_threat(sim, state, lsc.value)
    burning = state.burning()[0]
    d = np.hypot(*(np.argwhere(burning) - np.array(base_rc)).T) * CELL
    inst = build_instance(
        burning,
        state.intensity()[0],
        CELL,
        np.array([base_rc]),
        ("base",),
        np.array([0]),
        np.ones(1),
        np.ones(1, dtype=bool),
        slot_minutes=L,
        speed_m_per_min=300.0,
        battery_range_m=2.0 * d.max() + d.min(),
        kw_per_drop=1e6,
        safe_distance_m=150.0,
        risk=0.1,
        delivery=DeliveryModel(3.0, 0.4, 300.0),
        threat=threat,
    )
    order = np.argsort(inst.cells)
    return inst, int(order[0]), int(order[1])  # A's flat index is the smaller


@pytest.mark.parametrize(
    "wd, base, threatening",
    [
        pytest.param(270.0, (0, 23), "A", id="west-wind-A-upwind-of-the-block-base-by-B"),
        pytest.param(90.0, (11, 0), "B", id="east-wind-B-upwind-of-the-block-base-by-A"),
    ],
)
def test_the_fire_upwind_of_the_valued_block_is_served_first(wd, base, threatening):
    inst, a, b = _two_fires(wd, base)
    hot, other = (a, b) if threatening == "A" else (b, a)
    assert inst.threat[hot] > 1.5 * inst.threat[other]
    assert inst.usable()[:, 0].all() and inst.dist_m[hot, 0] > inst.dist_m[other, 0]  # greedy goes elsewhere
    res = plan_greedy_threat(inst)
    assert [s.cell for s in res.sorties] == [hot] and res.status == Status.HEURISTIC
    assert [s.cell for s in plan_greedy(inst).sorties] == [other]
    assert check_plan(inst, res.sorties) == []


def test_value_moves_the_threat_to_the_fire_that_reaches_it():
    """The same west wind: with the block worth 1 like the rest, A's threat falls to about B's."""
    flat, a, b = _two_fires(270.0, (0, 23), value_block=1.0)
    rich, _, _ = _two_fires(270.0, (0, 23), value_block=20.0)
    assert rich.threat[a] > 3 * flat.threat[a]
    assert rich.threat[b] == pytest.approx(flat.threat[b])
    assert flat.threat[a] == pytest.approx(flat.threat[b], rel=0.2)


def _bare(burning, intensity=20000.0, drones=1, base=(0, 0), battery_range_m=1e5):
    """A hand-built instance (no threat data): a 10x10 grid, 1 drop a cell, `drones` drones."""
    grid = np.zeros((10, 10), dtype=bool)
    for r, c in burning:
        grid[r, c] = True
    return build_instance(
        grid,
        np.full((10, 10), intensity),
        CELL,
        np.array([base]),
        ("base",),
        np.zeros(drones, dtype=np.int64),
        np.ones(drones),
        np.ones(drones, dtype=bool),
        slot_minutes=L,
        speed_m_per_min=300.0,
        battery_range_m=battery_range_m,
        kw_per_drop=1e6,
        safe_distance_m=0.0,
        risk=0.1,
    )


BLOCK = [(r, c) for r in (4, 5, 6) for c in (4, 5, 6)]


@pytest.mark.parametrize(
    "cells, open_sides",
    [
        pytest.param([(5, 5)], [8], id="lone-cell"),
        pytest.param([(5, 5), (5, 6)], [7, 7], id="pair"),
        pytest.param([(5, 5), (5, 7)], [7, 7], id="gap-of-two-read-as-the-spacing"),
        pytest.param(BLOCK, [5, 3, 5, 3, 0, 3, 5, 3, 5], id="3x3-block-centre-closed"),
    ],
)
def test_proxy_is_drops_times_open_sides(cells, open_sides):
    inst = _bare(cells, intensity=2.5e6)  # 3 drops a cell
    order = np.argsort([r * 10 + c for r, c in cells])
    np.testing.assert_array_equal(proxy_threat(inst), 3.0 * np.array(open_sides)[order])


@pytest.mark.parametrize(
    "threat, served",
    [
        pytest.param([1.0, 5.0, 2.0], 1, id="highest"),
        pytest.param([9.0, 0.0, 2.0], 0, id="highest-is-nearest"),
        pytest.param([2.0, 2.0, 2.0], 0, id="tie-nearest"),
        pytest.param([0.0, 0.0, 3.0], 2, id="highest-is-farthest"),
    ],
)
def test_a_lone_drone_flies_to_the_given_threat_first(threat, served):
    # cells 283, 608 and 854 m from the base; the battery holds the farthest round trip, no two sorties
    inst = _bare([(2, 2), (1, 6), (8, 3)], battery_range_m=1710.0)
    assert inst.usable().all()
    nearest = np.argsort(inst.dist_m[:, 0])  # the probes list the cells nearest first
    given = np.zeros(3)
    given[nearest] = threat
    inst = replace(inst, threat=given)
    served = int(nearest[served])
    assert [s.cell for s in plan_greedy_threat(inst).sorties] == [served]


def test_ties_go_to_the_nearer_cell_then_the_lower_index():
    inst = replace(_bare([(0, 3), (3, 0), (6, 6)]), threat=np.array([1.0, 1.0 + 1e-13, 1.0]))
    np.testing.assert_array_equal(threat_order(inst, inst.threat), [0, 1, 2])


def test_without_threat_data_the_proxy_orders_the_cells():
    inst = _bare([*BLOCK, (1, 1)], drones=1)
    assert inst.threat is None
    res = solve(inst, "greedy-threat")
    lone = int(np.flatnonzero(inst.cells == 11)[0])
    block = {int(i) for i in np.flatnonzero(inst.cells != 11)}
    # the lone cell (8 open sides) outranks every block cell; only the block's centre (closed) is last
    assert [s.cell for s in res.sorties][0] == lone and check_plan(inst, res.sorties) == []
    assert threat_order(inst, proxy_threat(inst))[-1] in block


def _slots(count=30):
    """`count` slots of the bundled scenarios: a few fire periods on, random battery, availability
    and carried overrun (every slot's instance from the mission's own `slot_instance`)."""
    rng = np.random.default_rng(97)
    names = ["forest20-a", "forest20-b", "forest20-c", "forest20-d", "sub40-east-wind", "sub40-two-fronts"]
    worlds = {n: build_world(load_scenario(n)) for n in names}
    out = []
    for k in range(count):
        w = worlds[names[k % len(names)]]
        state = ignite(w, seed=int(rng.integers(0, 1000)))
        for _ in range(int(rng.integers(0, 4))):
            w.sim.step(state)
        n = len(w.drone_base)
        battery = rng.uniform(0.15, 1.0, n)
        available = rng.random(n) < 0.8
        busy = np.where(rng.random(n) < 0.3, rng.uniform(0, 50, n), 0.0)
        out.append(slot_instance(w, state, battery, available, None, busy, lookahead="slot"))
    return out


@pytest.fixture(scope="module")
def slots():
    return _slots()


def test_every_plan_on_bundled_slots_is_valid_and_serves_the_top_servable_cell(slots):
    served_any = 0
    for inst in slots:
        assert inst.threat is not None and inst.threat.shape == (inst.n_cells,) and (inst.threat >= 0).all()
        res = plan_greedy_threat(inst)
        assert check_plan(inst, res.sorties) == []
        assert res.status in (Status.HEURISTIC, Status.NOTHING_TO_DO)
        usable = inst.usable()
        # the first cell in threat order that enough fresh drones could each fly alone is served
        first = next(
            (
                int(i)
                for i in threat_order(inst, inst.threat)
                if sum(fits(inst, int(l), [int(i)]) for l in np.flatnonzero(usable[i])) >= inst.drops_needed[i]
            ),
            None,
        )
        if first is not None:
            assert first in {s.cell for s in res.sorties}
            served_any += 1
    assert served_any >= 20


def test_plans_and_threats_are_deterministic(slots):
    for inst in slots[:6]:
        a, b = plan_greedy_threat(inst), plan_greedy_threat(inst)
        assert a.sorties == b.sorties
    w = build_world(load_scenario("forest20-d"))
    state = ignite(w, seed=4)
    first = fire_threat(w.sim, state, w.landscape.value)
    again = fire_threat(w.sim, state.take([0]), w.landscape.value)
    np.testing.assert_array_equal(first, again)
    assert first.sum() > 0


def test_greedy_threat_is_registered_and_handles_an_empty_slot():
    assert PLANNERS["greedy-threat"] is plan_greedy_threat
    inst = _bare([])
    res = plan_greedy_threat(inst)
    assert res.status == Status.NOTHING_TO_DO and res.sorties == []


def test_plan_run_and_bench_take_greedy_threat(tmp_path, capsys):
    assert main(["plan", "--scenario", "forest20-c", "--planner", "greedy-threat", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["planner"] == "greedy-threat" and out["sorties"]
    assert main(["run", "--scenario", "forest20-c", "--planner", "greedy-threat", "--out", str(tmp_path / "run")]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["planner"] == "greedy-threat" and summary["mission_cost"] > 0
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-c",
                "--planners",
                "greedy,greedy-threat",
                "--seeds",
                "2",
                "--workers",
                "1",
                "--out",
                str(tmp_path / "bench"),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((tmp_path / "bench" / "episodes.csv").open()))
    assert sorted(r["planner"] for r in rows) == ["greedy", "greedy", "greedy-threat", "greedy-threat"]
    assert "greedy-threat" in (tmp_path / "bench" / "table1.md").read_text()


def test_the_gym_policy_takes_greedy_threat():
    from pyroswarm.mission.gym import FireSwarmEnv, PlannerPolicy

    env = FireSwarmEnv("forest20-c", sorties_per_drone=16)
    obs, _ = env.reset(seed=1)
    policy = PlannerPolicy(env, "greedy-threat")
    obs, reward, term, trunc, info = env.step(policy(obs))
    assert info["dropped"] == 0 and np.isfinite(reward)
