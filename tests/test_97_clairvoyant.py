"""The clairvoyant reference: clones of the episode that see its own future draws, and the bench's regret to it."""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import load_scenario
from pyroswarm.errors import InputError
from pyroswarm.mission import clairvoyant as cv
from pyroswarm.mission.bench import regret, regret_markdown
from pyroswarm.mission.env import MissionEnv
from pyroswarm.mission.episode import TIMING_KEYS, run_episode
from pyroswarm.mission.suite import draw_scenario
from pyroswarm.plan.planners import PLANNERS, get_planner, plan_greedy
from pyroswarm.plan.result import order_sorties
from pyroswarm.plan.validate import check_plan


def tiny_toml(seed: int, drones: int, horizon: int, fuel: str, ws: float, kw_per_drop: float, battery_m: float) -> str:
    """A 7x7 fire found after one 30-minute slot, small enough to enumerate every plan sequence."""
    return f"""name = "tiny-{seed}-{drones}-{fuel}"
seed = {seed}
slot_minutes = 30
horizon_slots = {horizon}
detection_delay_minutes = 30

[landscape]
generator = "patchy"
rows = 7
cols = 7
seed = {seed}
fuel_types = ["{fuel}"]
nonfuel_fraction = 0.0

[weather]
ws_kmh = {ws}
wd_deg = 270.0

[ignition]
rc = [[3, 3]]

[fleet]
speed_m_per_min = 300
battery_range_m = {battery_m}
[[fleet.bases]]
name = "W"
row = 3
col = 0
drones = {drones}

[drops]
intensity_kw_per_m_per_drop = {kw_per_drop}

[objective]
burn = 5.0

[spread]
ros_cv = 0.2
"""


def suite_file(tmp_path: Path, seed: int, k: int) -> Path:
    s = draw_scenario(seed, k)
    p = tmp_path / f"{s.name}.toml"
    p.write_text(s.toml)
    return p


def fly_clairvoyant(env: MissionEnv, seed: int, time_limit: float = 60.0) -> tuple[float, float, list[list[str]]]:
    """(realised mission cost, the cost predicted at the first slot, check_plan's complaints per slot)
    of a clairvoyant episode run slot by slot."""
    obs, _ = env.reset(seed=seed)
    cost, predicted, bad = 0.0, None, []
    done = env.done
    while not done:
        res = cv.plan_clairvoyant(obs.instance, time_limit=time_limit, seed=seed + obs.slot)
        bad.append(check_plan(obs.instance, res.sorties))
        assert res.reason.startswith(cv.NOT_REAL)
        if predicted is None:
            predicted = env.memo[cv.MEMO_KEY]["predicted"]
        obs, reward, term, trunc, _ = env.step(res)
        cost -= reward
        done = term or trunc
    return cost, predicted, bad


# -- the clone sees the episode's own draws, and looking changes nothing -------------------------------
@pytest.mark.parametrize("distribution", ["lognormal", "normal"])
def test_the_context_generator_draws_the_episodes_delivery_times(monkeypatch, distribution):
    from pyroswarm.mission import env as env_mod
    from pyroswarm.mission.delivery import sample_tau

    drawn = []

    def recording(*args, **kw):
        out = sample_tau(*args, **kw)
        drawn.append(out)
        return out

    monkeypatch.setattr(env_mod, "sample_tau", recording)
    env = MissionEnv("forest20-d", delivery_distribution=distribution)
    obs, _ = env.reset(seed=5)
    for _ in range(2):
        inst = obs.instance
        want = sample_tau(inst.mu, inst.sigma, inst.context.generator(), distribution=distribution)
        obs, *_ = env.step(plan_greedy(inst))
        assert np.array_equal(drawn[-1], want)


@pytest.mark.parametrize("planner", ["greedy", "mip-ccro"])
def test_looking_at_the_future_draws_changes_no_other_planners_episode(monkeypatch, planner):
    """A planner that draws from the context's generator and then plans as `planner` gets `planner`'s
    episode, summary for summary: the env's own generator is only read."""
    inner = get_planner(planner)

    def peeking(inst, **kw):
        inst.context.generator().standard_normal(1000)
        return inner(inst, **kw)

    monkeypatch.setitem(PLANNERS, "peek", peeking)
    a = run_episode("forest20-b", planner, 3).summary
    b = run_episode("forest20-b", "peek", 3).summary
    drop = set(TIMING_KEYS) | {"planner"}
    assert {k: v for k, v in a.items() if k not in drop} == {k: v for k, v in b.items() if k not in drop}


def test_same_seed_same_clairvoyant_episode():
    a = run_episode("forest20-c", "clairvoyant", 1).summary
    b = run_episode("forest20-c", "clairvoyant", 1).summary
    assert {k: v for k, v in a.items() if k not in TIMING_KEYS} == {k: v for k, v in b.items() if k not in TIMING_KEYS}


@pytest.mark.parametrize(
    ("scenario", "seed", "greedy_slots"),
    [
        pytest.param("forest20-a", 0, 0, id="forest20-a-first-slot"),
        pytest.param("forest20-d", 2, 0, id="forest20-d-first-slot"),
        pytest.param("forest20-b", 1, 1, id="forest20-b-after-a-greedy-slot"),
        pytest.param("suite:8:1", 0, 0, id="suite8-001-ros-noise"),
    ],
)
@pytest.mark.slow
def test_the_clones_predicted_cost_is_the_realised_cost(tmp_path, scenario, seed, greedy_slots):
    """Clairvoyant's chosen sequence, flown by the real episode, costs exactly what the clone said."""
    if scenario.startswith("suite:"):
        _, s, k = scenario.split(":")
        scenario = str(suite_file(tmp_path, int(s), int(k)))
    env = MissionEnv(scenario)
    obs, _ = env.reset(seed=seed)
    for _ in range(greedy_slots):
        obs, *_ = env.step(plan_greedy(obs.instance))
    cv.plan_clairvoyant(obs.instance, time_limit=60.0, seed=seed)
    kept = env.memo[cv.MEMO_KEY]
    cost, done = 0.0, False
    for plan in kept["sequence"]:
        assert not done
        assert check_plan(obs.instance, plan) == []
        obs, reward, term, trunc, _ = env.step(plan)
        cost -= reward
        done = term or trunc
    assert done
    assert cost == pytest.approx(kept["predicted"], rel=1e-12, abs=1e-9)


@pytest.mark.parametrize(
    ("scenario", "seed"),
    [
        pytest.param("forest20-a", 1, id="forest20-a"),
        pytest.param("forest20-b", 0, id="forest20-b"),
        pytest.param("forest20-c", 0, id="forest20-c"),
        pytest.param("forest20-d", 1, id="forest20-d"),
        pytest.param("suite:8:0", 1, id="suite8-000"),
    ],
)
def test_never_worse_than_greedy_every_plan_valid(tmp_path, scenario, seed):
    """Greedy's whole episode is clairvoyant's first incumbent and the incumbent is a candidate every
    slot, so the realised cost is at most the first prediction, which is at most greedy's."""
    if scenario.startswith("suite:"):
        _, s, k = scenario.split(":")
        scenario = str(suite_file(tmp_path, int(s), int(k)))
    cost, predicted, bad = fly_clairvoyant(MissionEnv(scenario), seed)
    assert all(b == [] for b in bad), bad
    greedy = run_episode(scenario, "greedy", seed).summary["mission_cost"]
    assert cost <= predicted + 1e-9
    assert predicted <= greedy + 1e-9


# -- tiny missions against every plan sequence ---------------------------------------------------------
def every_plan(inst) -> list:
    """Every plan check_plan accepts: each cell gets no drop or ceil(g_i) drops from distinct drones."""
    usable = inst.usable()
    options = []
    for i in range(inst.n_cells):
        groups = itertools.combinations(np.flatnonzero(usable[i]).tolist(), int(inst.drops_needed[i]))
        options.append([()] + [tuple((l, i) for l in g) for g in groups])
    plans = (order_sorties(inst, [p for cell in combo for p in cell]) for combo in itertools.product(*options))
    return [p for p in plans if not check_plan(inst, p)]


def exhaustive(clone: cv.Clone) -> float:
    """The lowest mission cost over every sequence of valid plans, flown in clones of the episode."""
    if clone.done:
        return clone.cost
    best = np.inf
    for plan in every_plan(clone.instance()):
        nxt = clone.copy()
        nxt.fly(plan)
        best = min(best, exhaustive(nxt))
    return best


TINY = [  # seed, drones, horizon, fuel, wind, kW/m a drop puts out, battery range (m)
    pytest.param(3, 2, 3, "C-6", 11, 12000, 2500, id="C-6-two-drones-a"),
    pytest.param(5, 2, 3, "C-6", 13, 12000, 2500, id="C-6-two-drones-b"),
    pytest.param(1, 1, 3, "C-2", 11, 20000, 3000, id="C-2-one-drone-a"),
    pytest.param(3, 1, 3, "C-2", 13, 20000, 3000, id="C-2-one-drone-b"),
]


@pytest.mark.parametrize(("seed", "drones", "horizon", "fuel", "ws", "kw", "battery"), TINY)
def test_tiny_missions_against_every_plan_sequence(tmp_path, seed, drones, horizon, fuel, ws, kw, battery):
    """On missions small enough to enumerate, clairvoyant is never below the exhaustive optimum (which
    would mean a clone that lies) and within 1 % of it."""
    p = tmp_path / "tiny.toml"
    p.write_text(tiny_toml(seed, drones, horizon, fuel, ws, kw, battery))
    env = MissionEnv(load_scenario(p))
    obs, _ = env.reset(seed=seed)
    assert not env.done
    best = exhaustive(cv.Clone.of(obs.instance))
    cost, _, bad = fly_clairvoyant(env, seed)
    assert all(b == [] for b in bad)
    assert best - 1e-9 <= cost <= best * 1.01 + 1e-9


@pytest.mark.parametrize("cap", [pytest.param(3, id="over-the-cap"), pytest.param(10_000, id="all")])
def test_valid_plans_are_every_plan_or_none(tmp_path, cap):
    p = tmp_path / "tiny.toml"
    p.write_text(tiny_toml(3, 2, 3, "C-6", 11, 12000, 2500))
    env = MissionEnv(load_scenario(p))
    obs, _ = env.reset(seed=3)
    want = every_plan(obs.instance)
    got = cv.valid_plans(obs.instance, cap=cap)
    if cap < len(want):
        assert got is None
    else:
        assert sorted(sorted((s.drone, s.cell) for s in q) for q in got) == sorted(
            sorted((s.drone, s.cell) for s in q) for q in want
        )


# -- where it refuses to run, and the bench's regret ---------------------------------------------------
def test_clairvoyant_needs_the_mission(capsys):
    from dataclasses import replace

    env = MissionEnv("forest20-c")
    obs, _ = env.reset(seed=0)
    with pytest.raises(InputError, match="clairvoyant"):
        get_planner("clairvoyant")(replace(obs.instance, context=None), time_limit=5, gap=1e-3, seed=0)
    assert main(["plan", "--scenario", "forest20-c", "--planner", "clairvoyant"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "clairvoyant" in err[0] and "pyroswarm run" in err[0]


@pytest.mark.parametrize(
    ("cost", "ref", "want"),
    [
        pytest.param(110.0, 100.0, 0.1, id="worse"),
        pytest.param(90.0, 100.0, -0.1, id="better"),
        pytest.param(0.0, 0.0, 0.0, id="both-zero"),
        pytest.param(1.0, 0.0, np.inf, id="reference-zero"),
    ],
)
def test_regret_is_relative_to_the_reference(cost, ref, want):
    assert regret(cost, ref) == pytest.approx(want)


def test_regret_table_per_scenario_and_in_total():
    episodes = [
        ("a", "clairvoyant", 0, 100.0),
        ("a", "clairvoyant", 1, 300.0),
        ("a", "greedy", 0, 250.0),
        ("a", "greedy", 1, 250.0),
        ("b", "clairvoyant", 0, 50.0),
        ("b", "greedy", 0, 40.0),
    ]
    rows = [
        {
            "scenario_arg": s,
            "scenario": s,
            "planner": p,
            "seed": k,
            "extinguished": True,
            "burn_cost": 1.0,
            "moves": 1.0,
            "mission_cost": c,
        }
        for s, p, k, c in episodes
    ]
    md = regret_markdown(rows, ["a", "b"], ["greedy", "clairvoyant"])
    lines = {
        line.split("|")[1].strip(): [x.strip() for x in line.split("|")[2:-1]]
        for line in md.splitlines()
        if line.startswith("| ") and "---" not in line
    }
    assert lines["a"] == ["200.0", "+25.0%"]
    assert lines["b"] == ["50.0", "-20.0%"]
    assert lines["**total**"] == ["–", "+16.0%"]  # (250 + 40) / (200 + 50) - 1


def test_bench_reports_regret_to_clairvoyant(tmp_path, capsys):
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(tiny_toml(3, 2, 3, "C-6", 11, 12000, 2500))
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                f"forest20-c,{tiny}",
                "--planners",
                "greedy,clairvoyant",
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
    capsys.readouterr()
    md = (out / "table1.md").read_text()
    assert "Over all 2 scenarios, against clairvoyant" in md and "### Regret to clairvoyant" in md
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    cost = {(r["scenario"], r["planner"]): float(r["mission_cost"]) for r in rows}
    table = md[md.index("### Regret to clairvoyant") :]
    for name in ("forest20-c", "tiny-3-2-C-6"):
        want = (cost[name, "greedy"] - cost[name, "clairvoyant"]) / cost[name, "clairvoyant"]
        line = next(x for x in table.splitlines() if x.startswith(f"| {name} |"))
        assert line.split("|")[3].strip() == f"{want:+.1%}"
        assert cost[name, "clairvoyant"] <= cost[name, "greedy"] + 1e-9


def test_a_one_scenario_bench_reports_its_regret_to_clairvoyant_too(tmp_path, capsys):
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(tiny_toml(3, 2, 3, "C-6", 11, 12000, 2500))
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                str(tiny),
                "--planners",
                "none,clairvoyant",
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
    capsys.readouterr()
    md = (out / "table1.md").read_text()
    assert "### Regret to clairvoyant" in md and "Over all" not in md
