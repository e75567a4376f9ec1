"""Decisions over missions: the value of the future, the random scenario suite, the rollout reference."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import load_scenario
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import BURNING, UNBURNED
from pyroswarm.mission.env import MissionEnv
from pyroswarm.mission.episode import TIMING_KEYS, run_episode
from pyroswarm.mission.future import front_cells, future_damage
from pyroswarm.mission.suite import draw_scenario, draw_suite, parse_suite, write_suite
from pyroswarm.mission.world import build_world, ignite, slot_instance
from pyroswarm.plan.validate import check_plan


def scenario_with(tmp_path, base, section: str, line: str):
    """A bundled scenario (by name) or a scenario file (a Path) with `line` added to its [section]."""
    from pyroswarm.config import bundled_scenarios

    src = base if isinstance(base, Path) else bundled_scenarios()[base]
    p = tmp_path / f"{src.stem}-{abs(hash(line))}.toml"
    p.write_text(src.read_text().replace(f"[{section}]\n", f"[{section}]\n{line}\n", 1))
    return p


def drawn(seed: int, k: int) -> str:
    """Scenario k of random suite `seed` without the communities the suite may give it: the fire and
    fleet these tests were written for (the communities come from a stream of their own)."""
    return "".join(
        line for line in draw_scenario(seed, k).toml.splitlines(keepends=True) if not line.startswith("communit")
    )


def model_only(tmp_path, toml: str) -> Path:
    """A scenario file of `toml` whose mip-ccro flies the model's own plans (no engine check), for the
    tests of the value of the future the model uses."""
    p = tmp_path / "s.toml"
    p.write_text(toml.replace("[objective]\n", "[objective]\ncheck_samples = 0\n", 1))
    assert "check_samples = 0" in p.read_text()
    return p


def _lone_cell_run(world, state, burning, cell, noise, left):
    """One engine run written out: every burning cell but `cell` put out, one period, then `left`
    more. Returns (cells ever ignited after the first period, after the last), flat bool."""
    one = state.take([0])
    if noise is not None:
        one.noise = np.array([noise], dtype=np.float32)
    mask = burning.copy()
    mask[cell] = False
    world.sim.quench(one, mask.reshape(1, world.landscape.rows, world.landscape.cols))
    world.sim.step(one)
    first = one.ever_ignited()[0].reshape(-1).copy()
    for _ in range(left):
        world.sim.step(one)
    return first, one.ever_ignited()[0].reshape(-1)


@pytest.mark.parametrize("scenario", ["forest20-a", "sub40-two-fronts"])
def test_future_damage_is_the_lone_cell_run_by_hand(scenario):
    """d_i against one engine run per cell written out here: every other burning cell put out, one
    period, then the rest of the horizon; interior cells (nothing left to ignite) get 0 without a run."""
    world = build_world(load_scenario(scenario))
    state = ignite(world, 1)
    value = world.landscape.value
    left = 4
    d = future_damage(world.sim, state, value, left, seed=3)
    burning = state.burning()[0].reshape(-1)
    cells = np.flatnonzero(burning)
    front = front_cells(state).reshape(-1)
    assert d.shape == cells.shape and (d >= 0).all()
    st = state.status[0]
    for k, c in enumerate(cells):
        r, col = divmod(int(c), world.landscape.cols)
        nb = st[r : r + 3, col : col + 3]
        assert front[c] == bool((nb == UNBURNED).any())
        if not front[c]:
            assert d[k] == 0.0
            continue
        cv = world.sim.settings.ros_cv
        # the planner does not know the episode's noise: it averages over 4 draws of its own
        draws = [1.0 + cv * abs(z) for z in np.random.default_rng(3).standard_normal(4)] if cv > 0 else [None]
        want = 0.0
        for noise in draws:
            first, last = _lone_cell_run(world, state, burning, c, noise, left)
            want += float(value.reshape(-1)[last].sum() - value.reshape(-1)[first].sum()) / len(draws)
        assert d[k] == pytest.approx(want)
    assert (d > 0).sum() >= 2
    assert np.all(future_damage(world.sim, state, value, 0) == 0.0)
    assert np.array_equal(d, future_damage(world.sim, state, value, left, seed=3))  # seeded


@pytest.mark.parametrize("scenario", ["forest20-b", "sub40-two-fronts"])
def test_holdover_floors_the_front_cells_at_their_cheapest_open_neighbour(scenario):
    """With a holdover h, d_i = max(d_i without it, h x the least value of i's unburned neighbours)
    for front cells (neighbours read off the grid by hand, random cell values), and nothing changes
    for the others. h is picked so that the floor binds for about half the front cells."""
    world = build_world(load_scenario(scenario))
    state = ignite(world, 4)
    value = np.random.default_rng(7).uniform(0.5, 3.0, world.landscape.rows * world.landscape.cols)
    d0 = future_damage(world.sim, state, value, 3, seed=2)
    cells = np.flatnonzero(state.burning()[0].reshape(-1))
    st = state.status[0]
    cols = world.landscape.cols
    least = np.full(cells.size, np.nan)
    for k, c in enumerate(cells):
        r, col = divmod(int(c), cols)
        open_ = [
            value[(r + dr - 1) * cols + col + dc - 1]
            for dr in range(3)
            for dc in range(3)
            if (dr, dc) != (1, 1) and st[r + dr, col + dc] == UNBURNED
        ]
        if open_:
            least[k] = min(open_)
    front = np.isfinite(least)
    h = float(np.median(d0[front] / least[front])) + 0.01
    d = future_damage(world.sim, state, value, 3, seed=2, holdover=h)
    assert np.all(d[~front] == 0.0) and np.all(d0[~front] == 0.0)
    assert d[front] == pytest.approx(np.maximum(d0[front], h * least[front]))
    raised = d[front] > d0[front] + 1e-12
    assert raised.any() and not raised.all()
    assert np.array_equal(d0, future_damage(world.sim, state, value, 3, seed=2, holdover=0.0))


def test_a_lit_cell_that_cannot_spread_is_put_out_with_the_holdover(tmp_path):
    """Scenario 11 of suite 1 leaves, after its first slot, a burning cell whose unburned neighbours
    cannot ignite under its constant weather: its runs spread nowhere (d = 0). Without a holdover
    mip-ccro never flies to it and the fire is never out; with the default it is put out (as greedy
    does) and the mission costs less."""
    p = model_only(tmp_path, drawn(1, 11))
    off = scenario_with(tmp_path, p, "objective", "holdover = 0.0")
    on = run_episode(str(p), "mip-ccro", 2).summary
    without = run_episode(str(off), "mip-ccro", 2).summary
    greedy = run_episode(str(p), "greedy", 2).summary
    assert on["extinguished"] and greedy["extinguished"] and not without["extinguished"]
    assert on["mission_cost"] < without["mission_cost"]


def _suite_world(tmp_path, seed: int, k: int):
    p = tmp_path / f"suite{seed}-{k}.toml"
    p.write_text(drawn(seed, k))
    return build_world(load_scenario(p))


def _fleet_by_hand(world, st, capacity: int):
    """FleetModel.take for simulation 0 written out: front cells (burning, an unburned neighbour)
    within the battery's round trip, nearest base first (ties by cell id), taken until the next one's
    drops would pass `capacity`. Returns (cells put out, metres flown, bases used)."""
    import math

    from pyroswarm.fire.engine import drops_needed

    s = world.scenario
    rows, cols = world.landscape.rows, world.landscape.cols
    status, hfi = st.cells()[0], st.intensity()[0]
    cand = []
    for r in range(rows):
        for c in range(cols):
            if status[r, c] != BURNING:
                continue
            if not any(
                0 <= r + a < rows and 0 <= c + b < cols and status[r + a, c + b] == UNBURNED
                for a in (-1, 0, 1)
                for b in (-1, 0, 1)
                if a or b
            ):
                continue
            dist = [math.hypot(r - br, c - bc) * world.landscape.cell_size_m for br, bc in world.base_rc]
            if 2 * min(dist) <= s.fleet.battery_range_m:
                cand.append((min(dist), r * cols + c, int(np.argmin(dist)), r, c))
    taken, flown, bases, total = [], 0.0, set(), 0
    for dist, cell, base, r, c in sorted(cand):
        need = int(drops_needed(np.array([hfi[r, c]]), s.drops.intensity_kw_per_m_per_drop)[0])
        if total + need > capacity:
            break
        total += need
        taken.append(cell)
        flown += need * 2 * dist
        bases.add(base)
    return taken, flown, len(bases)


def _fleet_of(world, state, inst):
    from pyroswarm.mission.future import FleetModel
    from pyroswarm.plan.feasibility import greedy_pairs

    return FleetModel.for_slot(
        world.sim, inst, world.base_rc, world.scenario.drops.intensity_kw_per_m_per_drop, len(greedy_pairs(inst))
    )


@pytest.mark.parametrize(("suite", "k", "slots"), [(3, 4, 0), (3, 4, 3), (1, 5, 0), (0, 2, 1)])
def test_fleet_model_takes_the_nearest_front_cells_by_hand(tmp_path, suite, k, slots):
    world = _suite_world(tmp_path, suite, k)
    state = ignite(world, 0)
    for _ in range(slots):
        world.sim.step(state)
    n = len(world.drone_base)
    inst = slot_instance(world, state, np.ones(n), np.ones(n, dtype=bool), None, lookahead="slot")
    fleet = _fleet_of(world, state, inst)
    mask, flown, used = fleet.take(state.take([0, 0]))  # a batch of two copies: both the same
    cells, metres, bases = _fleet_by_hand(world, state, fleet.capacity)
    assert np.flatnonzero(mask[0]).tolist() == sorted(cells) and np.array_equal(mask[0], mask[1])
    assert flown[0] == pytest.approx(metres) and used[0] == bases and cells


def _fought_by_hand(world, state, fleet, value, left):
    """fought_damage written out, one engine run at a time (no ROS noise in these scenarios)."""
    shape = (world.landscape.rows, world.landscape.cols)
    taken0 = set(_fleet_by_hand(world, state, fleet.capacity)[0])

    def future(flip):
        one = state.take([0])
        now = taken0 ^ {flip} if flip is not None else taken0
        mask = np.zeros(shape[0] * shape[1], dtype=bool)
        mask[list(now)] = True
        world.sim.quench(one, mask.reshape(1, *shape))
        world.sim.step(one)
        first = float(one.burned_value(value)[0])
        for _ in range(left):
            cells = _fleet_by_hand(world, one, fleet.capacity)[0]
            mask = np.zeros(shape[0] * shape[1], dtype=bool)
            mask[cells] = True
            world.sim.quench(one, mask.reshape(1, *shape))
            world.sim.step(one)
        return float(one.burned_value(value)[0]) - first

    base = future(None)
    burning = np.flatnonzero(state.burning()[0].reshape(-1))
    front = set(np.flatnonzero(front_cells(state).reshape(-1)).tolist())
    out = []
    for cell in burning.tolist():
        if cell not in front:
            out.append(0.0)
            continue
        f = future(cell)
        out.append(max(0.0, f - base if cell in taken0 else base - f))
    return np.array(out)


@pytest.mark.parametrize("chunk", [None, 1])
def test_fought_damage_is_the_flipped_run_by_hand(tmp_path, monkeypatch, chunk):
    """Per front cell: the future burn with the fleet model fighting on, with and without that cell's
    decision of this slot flipped, against runs written out here (and in chunks of one run)."""
    import pyroswarm.mission.future as fut

    world = _suite_world(tmp_path, 3, 4)
    assert world.scenario.spread.ros_cv == 0.0
    state = ignite(world, 0)
    n = len(world.drone_base)
    inst = slot_instance(world, state, np.ones(n), np.ones(n, dtype=bool), None, lookahead="slot")
    fleet = _fleet_of(world, state, inst)
    if chunk:
        monkeypatch.setattr(fut, "MEMORY_PER_CHUNK", 1.0)
    value = world.landscape.value
    got = fut.fought_damage(world.sim, state.take([0]), value, 3, fleet)
    want = _fought_by_hand(world, state, fleet, value, 3)
    assert np.allclose(got, want) and (got > 0).any() and (got == 0).any()
    assert np.all(fut.fought_damage(world.sim, state.take([0]), value, 0, fleet) == 0.0)


@pytest.mark.parametrize(
    ("suite", "k", "pays", "out"),
    [(3, 4, False, False), (3, 21, False, False), (1, 5, True, True), (7, 13, False, True)],
)
def test_fight_pays_compares_the_weighted_costs_by_hand(tmp_path, suite, k, pays, out):
    """The fleet model fighting to the window's end against nothing flying, each run written out:
    burn weight x burn added + base weight x bases a slot + move weight x metres; and the share of the
    fighting runs that end with nothing burning."""
    from pyroswarm.mission.future import fight_pays

    world = _suite_world(tmp_path, suite, k)
    state = ignite(world, 0)
    n = len(world.drone_base)
    inst = slot_instance(world, state, np.ones(n), np.ones(n, dtype=bool), None, lookahead="slot")
    fleet = _fleet_of(world, state, inst)
    value, w, left = world.landscape.value, inst.weights, world.scenario.general.horizon_slots - 1
    shape = (world.landscape.rows, world.landscape.cols)
    cv, samples = world.scenario.spread.ros_cv, 3
    noise = 1.0 + cv * np.abs(np.random.default_rng(7).standard_normal(samples)) if cv > 0 else [None]
    cost, put_out = [], 0
    for fight in (True, False):
        total = 0.0
        for z in noise:  # the mean over the ROS noise draws (one run without noise)
            one = state.take([0])
            if z is not None:
                one.noise = np.array([z], dtype=np.float32)
            start, spent = float(one.burned_value(value)[0]), 0.0
            for _ in range(left + 1):
                if not one.any_burning()[0]:
                    break
                if fight:
                    cells, metres, bases = _fleet_by_hand(world, one, fleet.capacity)
                    mask = np.zeros(shape[0] * shape[1], dtype=bool)
                    mask[cells] = True
                    world.sim.quench(one, mask.reshape(1, *shape))
                    spent += w.move * metres + w.base * bases
                world.sim.step(one)
            total += w.burn * (float(one.burned_value(value)[0]) - start) + spent
            put_out += int(fight and not one.any_burning()[0])
        cost.append(total / len(noise))
    got = fight_pays(world.sim, state.take([0]), value, left, fleet, w, samples=samples, seed=7)
    assert got[1] == pytest.approx(cost[0]) and got[2] == pytest.approx(cost[1])
    assert got[0] is pays and (cost[0] < cost[1]) is pays
    assert got[3] == pytest.approx(put_out / len(noise)) and (got[3] >= 0.5) is out


@pytest.mark.parametrize(
    ("scenario", "drones"),
    [
        ("sub40-east-wind", None),
        ("forest20-d", None),
        ("forest20-d", 1),
        ("patchy100-eight-fires", None),
        ((3, 4), None),
        ((1, 5), None),
        ((7, 13), None),
    ],
)
def test_the_value_of_the_future_is_weighed_by_what_the_fleet_can_do(tmp_path, scenario, drones):
    """rho = greedy's drops / the drops the fire needs. A fleet that could put the fire out within
    CONTAIN_SLOTS slots at that rate keeps d (its holdover floor counted for every slot of the
    window). Below, where fighting on pays by the weights, d with its floor counted once; elsewhere
    the fought value, at most d, with the holdover's floor."""
    from pyroswarm.mission.future import CONTAIN_SLOTS, fight_pays, fought_damage, least_open_value
    from pyroswarm.plan.feasibility import greedy_pairs

    world = _suite_world(tmp_path, *scenario) if isinstance(scenario, tuple) else build_world(load_scenario(scenario))
    state = ignite(world, 0)
    n = len(world.drone_base)
    o, left, value = world.scenario.objective, world.scenario.general.horizon_slots - 1, world.landscape.value
    d = future_damage(world.sim, state.take([0]), value, left, samples=o.future_samples, seed=0, holdover=o.holdover)
    available = np.arange(n) < (drones or n)
    inst = slot_instance(world, state, np.ones(n), available, None, seed=0)
    rho = min(1.0, len(greedy_pairs(inst)) / inst.drops_needed.sum())
    branch = "winning"
    if CONTAIN_SLOTS * rho >= 1.0:  # the holdover's floor once for every slot of the window
        d_won = future_damage(
            world.sim, state.take([0]), value, left, samples=o.future_samples, seed=0, holdover=o.holdover * left
        )
        assert np.array_equal(inst.future, d_won)
    else:
        fleet = _fleet_of(world, state, inst)
        pays = fight_pays(world.sim, state.take([0]), value, left, fleet, inst.weights, samples=o.future_samples)[0]
        if pays:
            branch = "fight"
            assert np.array_equal(inst.future, d)
        else:
            branch = "economize"
            f = np.minimum(fought_damage(world.sim, state.take([0]), value, left, fleet, samples=o.future_samples), d)
            cells = np.flatnonzero(state.burning()[0].reshape(-1))
            front = np.flatnonzero(front_cells(state).reshape(-1))
            f[np.searchsorted(cells, front)] = np.maximum(
                f[np.searchsorted(cells, front)], o.holdover * least_open_value(state, value, front)
            )
            assert np.allclose(inst.future, f) and inst.future.sum() < d.sum()
    expect = {"sub40-east-wind": "winning", (3, 4): "economize", (1, 5): "fight", (7, 13): "economize"}
    if drones is None and scenario in expect:
        assert branch == expect[scenario]
    if scenario == "patchy100-eight-fires" or drones == 1:
        assert branch != "winning"  # these the fleet cannot put out within CONTAIN_SLOTS slots


def test_a_winning_fleet_puts_out_the_last_lit_cell(tmp_path):
    """Scenario 18 of suite 5: after the first slot one cell stays lit beside fuel it cannot ignite
    (burn weight 2.8, two bases). A sortie and a base cost more than one cell, so a floor counted
    once left it lit to the horizon; counted for every slot of the window (the fleet is winning) it
    is put out, as greedy does, at greedy's cost. Without the floor the fire is not out."""
    p = model_only(tmp_path, drawn(5, 18))
    off = scenario_with(tmp_path, p, "objective", "holdover = 0.0")
    on = run_episode(str(p), "mip-ccro", 0).summary
    greedy = run_episode(str(p), "greedy", 0).summary
    assert on["extinguished"] and greedy["extinguished"]
    assert on["mission_cost"] <= greedy["mission_cost"] + 1e-9
    assert not run_episode(str(off), "mip-ccro", 0).summary["extinguished"]


@pytest.mark.slow
def test_a_fire_not_worth_its_flights_flies_less_than_greedy(tmp_path):
    """Scenario 4 of suite 3: one base, a 100x100 fire the 17 drones cannot stop, where flying
    nothing costs less than greedy's fight. mip-ccro burns no more than greedy and flies less, at a
    lower mission cost."""
    p = model_only(tmp_path, drawn(3, 4))
    mip = run_episode(str(p), "mip-ccro", 0).summary
    greedy = run_episode(str(p), "greedy", 0).summary
    assert mip["burn_cost"] <= greedy["burn_cost"] * 1.05 + 1
    assert mip["moves"] < greedy["moves"] and mip["mission_cost"] < greedy["mission_cost"]


def test_lookahead_key_selects_the_objective(tmp_path):
    """`objective.lookahead = "slot"` is the paper's C_t+1; the default ("mission") adds the value of
    the future and counts quenched cells as burned; anything else is a one-line error naming the key."""
    mission = slot_instance_of(load_scenario("forest20-b"))
    assert mission.future is not None and mission.quenched_value is not None
    paper = slot_instance_of(load_scenario(scenario_with(tmp_path, "forest20-b", "objective", 'lookahead = "slot"')))
    assert paper.future is None and paper.quenched_value is None
    bad = scenario_with(tmp_path, "forest20-b", "objective", 'lookahead = "week"')
    with pytest.raises(InputError, match="objective.lookahead"):
        load_scenario(bad)


def slot_instance_of(scn):
    world = build_world(scn)
    state = ignite(world, 0)
    n = len(world.drone_base)
    return slot_instance(world, state, np.ones(n), np.ones(n, dtype=bool), None)


def test_suite_is_a_function_of_seed_and_index(tmp_path):
    assert parse_suite("random:7") == (7, 0) and parse_suite("random:3:11") == (3, 11)
    for bad in ("random:0", "random", "suite:3", "random:3:x"):
        with pytest.raises(InputError, match="--suite"):
            parse_suite(bad)
    five = draw_suite(5, 4)
    assert [s.toml for s in five] == [s.toml for s in draw_suite(8, 4)[:5]]
    assert draw_scenario(4, 2).toml == five[2].toml
    assert draw_scenario(5, 2).toml != five[2].toml


def test_suite_scenarios_are_valid_and_within_the_drawn_ranges(tmp_path):
    """Every drawn file loads; 1-4 bases, 4-50 drones, burn weight 1-10, drop intensity 3-10 MW/m,
    1-3 ignitions, 1-4 h delay; the bases are safe when the fire is found and a drone can reach it."""
    paths = write_suite(12, 9, tmp_path / "suite")
    generated = bundled = 0
    for p in paths:
        scn = load_scenario(p)
        assert 1 <= len(scn.bases) <= 4 and 4 <= sum(b.drones for b in scn.bases) <= 50
        assert all(b.drones >= 1 for b in scn.bases)
        assert 1.0 <= scn.objective.burn <= 10.0
        assert 3000 <= scn.drops.intensity_kw_per_m_per_drop <= 10000
        assert 1 <= len(scn.ignition.cells) <= 3
        assert 60 <= scn.general.detection_delay_minutes <= 240
        lsc = scn.landscape
        if lsc.generator:
            generated += 1
            assert 20 <= lsc.rows <= 100 and lsc.rows == lsc.cols
        else:
            bundled += 1
        if scn.weather.file is None:
            assert 0.0 <= scn.weather.ws_kmh <= 40.0
        world = build_world(scn)
        state = ignite(world, scn.general.seed)
        if world.sim.settings.ros_cv == 0:
            n = len(world.drone_base)
            inst = slot_instance(world, state, np.ones(n), np.ones(n, dtype=bool), None, lookahead="slot")
            assert inst.base_safe.all(), p.name
            assert (state.cells()[0] == BURNING).any()
    assert generated and bundled


def test_rollout_is_valid_seeded_and_needs_a_mission():
    from pyroswarm.plan.planners import get_planner

    env = MissionEnv("forest20-c")
    obs, _ = env.reset(seed=2)
    inst = obs.instance
    res = get_planner("rollout")(inst, time_limit=30, seed=2)
    assert check_plan(inst, res.sorties) == []
    assert "candidates" in res.reason
    from dataclasses import replace

    with pytest.raises(InputError, match="rollout"):
        get_planner("rollout")(replace(inst, context=None))
    a = run_episode("forest20-c", "rollout", 1).summary
    b = run_episode("forest20-c", "rollout", 1).summary
    assert {k: v for k, v in a.items() if k not in TIMING_KEYS} == {k: v for k, v in b.items() if k not in TIMING_KEYS}


def test_rollout_picks_the_candidate_with_the_lowest_mean_cost():
    """The rollout's plan is the candidate whose mean cost over its samples (recomputed here from the
    same draws) is lowest; greedy's plan and no sorties are among the candidates, and on a fire greedy
    can put out, doing nothing costs more."""
    from pyroswarm.mission import rollout

    env = MissionEnv("forest20-b")
    obs, _ = env.reset(seed=0)
    inst = obs.instance
    res = rollout.plan_rollout(inst, time_limit=300.0, seed=4)
    cands = rollout.candidates(inst, 60.0, 1e-3, 4)
    names = [n for n, _ in cands]
    assert names[0] == "greedy" and "none" in names
    cv = env.world.sim.settings.ros_cv
    costs = np.zeros(len(cands))
    for k in range(rollout.SAMPLES):
        draw, noise = rollout.sample_draw(4, inst.context.slot, k, cv)
        costs += [rollout.simulate(inst.context, inst, plan, np.random.default_rng(draw), noise) for _, plan in cands]
    best = int(np.argmin(costs))
    assert sorted((s.drone, s.cell) for s in res.sorties) == sorted((s.drone, s.cell) for s in cands[best][1])
    assert res.reason.startswith(names[best])
    assert costs[names.index("none")] > costs[0]


@pytest.mark.slow
def test_bench_suite_writes_tables_and_the_drawn_files(tmp_path, capsys):
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--suite",
                "random:2:3",
                "--planners",
                "greedy,none",
                "--seeds",
                "1",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    md = (out / "table1.md").read_text()
    assert "--suite random:2:3" in md and "--time-limit" in md
    assert "Over all 2 scenarios, against greedy" in md and "regret to greedy" in md
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 4 and {r["planner"] for r in rows} == {"greedy", "none"}
    files = sorted(p.name for p in (out / "suite").glob("*.toml"))
    assert files == ["suite3-000.toml", "suite3-001.toml"]
    assert (out / "suite" / files[0]).read_text() == draw_scenario(3, 0).toml
    capsys.readouterr()
    assert main(["bench", "--suite", "random:x", "--out", str(tmp_path / "b2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--suite" in err[0]
    assert not (tmp_path / "b2").exists()


def test_mission_cost_is_the_weighted_outcome():
    """summary.json's mission_cost = burn x burn cost added after detection + base x bases used per
    slot + move x metres flown, from the slot rows."""
    from pyroswarm.config import load_scenario

    ep = run_episode("forest20-b", "greedy", 3)
    w = load_scenario("forest20-b").objective
    env = MissionEnv("forest20-b")
    _, info = env.reset(seed=3)
    want = (
        w.burn * (ep.summary["burn_cost"] - info["burn_cost"])
        + w.base * sum(s.bases_active for s in ep.slots)
        + w.move * sum(s.distance_m for s in ep.slots)
    )
    assert ep.summary["mission_cost"] == pytest.approx(want)


def test_bench_lookahead_override_reproduces_the_paper_objective(tmp_path, capsys):
    """--lookahead slot runs every scenario with the paper's one-slot objective: on forest20-b with
    burn = 1 the one-slot planner never flies (one hour's saving never pays for a base), the default
    one does."""
    from pyroswarm.config import with_lookahead

    scn = with_lookahead(load_scenario("forest20-b"), "slot")
    assert scn.objective.lookahead == "slot"
    assert load_scenario("forest20-b").objective.lookahead == "mission"
    with pytest.raises(InputError, match="--lookahead"):
        with_lookahead(scn, "day")
    path = scenario_with(tmp_path, "forest20-b", "objective", "")
    text = path.read_text().replace("burn = 10.0", "burn = 1.0")
    path.write_text(text)
    moves = {}
    for la in ("slot", "mission"):
        out = tmp_path / la
        assert (
            main(
                [
                    "bench",
                    "--scenarios",
                    str(path),
                    "--planners",
                    "mip-ccro",
                    "--seeds",
                    "1",
                    "--workers",
                    "1",
                    "--lookahead",
                    la,
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        moves[la] = float(next(csv.DictReader((out / "episodes.csv").open()))["moves"])
        assert f"--lookahead {la}" in (out / "table1.md").read_text()
    assert moves["slot"] == 0.0 and moves["mission"] > 0.0
    capsys.readouterr()


def test_run_takes_the_lookahead_override(tmp_path, capsys):
    """`run --lookahead slot` plans with the paper's objective: on forest20-b at burn = 1 it flies
    nothing, where the scenario's default objective flies."""
    import json

    path = scenario_with(tmp_path, "forest20-b", "objective", "")
    path.write_text(path.read_text().replace("burn = 10.0", "burn = 1.0"))
    moves = {}
    for la in ("slot", "mission"):
        out = tmp_path / f"run-{la}"
        assert (
            main(
                [
                    "run",
                    "--scenario",
                    str(path),
                    "--planner",
                    "mip-ccro",
                    "--lookahead",
                    la,
                    "--seed",
                    "0",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        moves[la] = json.loads((out / "summary.json").read_text())["moves"]
    assert moves["slot"] == 0.0 and moves["mission"] > 0.0
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:  # argparse's own usage error for a value outside the choices
        main(["run", "--scenario", str(path), "--planner", "greedy", "--lookahead", "week"])
    assert exc.value.code == 2 and "--lookahead" in capsys.readouterr().err
