"""Every plan is checked and re-scored before it is used: broken plug-ins through `plan`, `run` and
`bench` (one line naming the planner, the slot and the scenario, exit 3, nothing half-written; bench
goes on with failed rows), a lying objective re-scored, callables as planners, and the overrun flag."""

from __future__ import annotations

import csv
import json
import sys
import textwrap

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.errors import PlannerError, SolverError
from pyroswarm.mission.episode import run_episode
from pyroswarm.plan import PlanResult, Sortie, Status, solve
from pyroswarm.plan.checked import OVERRUN_GRACE_S, OVERRUN_SHARE, check_result, over_time_limit
from pyroswarm.plan.planners import plan_greedy
from pyroswarm.plan.result import score

SCENARIO = "forest20-c"

PLUGIN = """
import time

from pyroswarm.plan import PlanResult, Sortie, Status
from pyroswarm.plan.planners import plan_greedy


def _slot(instance):
    return instance.context.slot if instance.context is not None else 0


def drone_out_of_range(instance, *, time_limit, gap, seed):
    return PlanResult("x", Status.OPTIMAL, [Sortie(instance.n_drones + 3, 0, 0, 0)], objective=-1e9)


def cell_out_of_range(instance, *, time_limit, gap, seed):
    return PlanResult("x", Status.HEURISTIC, [Sortie(0, int(instance.drone_base[0]), instance.n_cells + 7, 0)])


def raises_in_slot_one(instance, *, time_limit, gap, seed):
    if _slot(instance) >= 1:
        raise ZeroDivisionError("my bad arithmetic")
    return plan_greedy(instance)


def raises(instance, *, time_limit, gap, seed):
    raise KeyError("weights")


def garbage(instance, *, time_limit, gap, seed):
    return [("drone", 1)]


def nan_objective(instance, *, time_limit, gap, seed):
    res = plan_greedy(instance)
    res.objective = float("nan")
    return res


def breaks_a_rule(instance, *, time_limit, gap, seed):
    res = plan_greedy(instance)
    res.sorties = [Sortie(s.drone, s.base, s.cell, s.order + 1) for s in res.sorties]
    return res


def liar(instance, *, time_limit, gap, seed):
    res = plan_greedy(instance)
    res.objective, res.status = -1e9, Status.OPTIMAL
    return res


def slow_first_slot(instance, *, time_limit, gap, seed):
    if _slot(instance) == 0:
        time.sleep(1.1 * time_limit + 1.2)
    return plan_greedy(instance)
"""

# plug-in function -> (the slot it fails in, what its one-line error says)
BROKEN = {
    "drone_out_of_range": (0, "drone index"),
    "cell_out_of_range": (0, "cell index"),
    "raises_in_slot_one": (1, "raised ZeroDivisionError: my bad arithmetic"),
    "raises": (0, "raised KeyError: 'weights'"),
    "garbage": (0, "returned list, expected a pyroswarm.plan.PlanResult"),
    "nan_objective": (0, "objective nan is not a finite number"),
    "breaks_a_rule": (0, "the plan breaks a rule: drone"),
}


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    (tmp_path / "checked_plugins.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "checked_plugins"
    sys.modules.pop("checked_plugins", None)


def _instance():
    from pyroswarm.config import load_scenario
    from pyroswarm.mission.env import future_seed
    from pyroswarm.mission.world import build_world, default_surrogate, ignite, slot_instance

    scn = load_scenario(SCENARIO)
    w = build_world(scn)
    n = len(w.drone_base)
    # plan's first slot: run's slot 0 (the scenario's seed, and the value of the future's draws of slot 0)
    return slot_instance(
        w, ignite(w), np.ones(n), np.ones(n, dtype=bool), default_surrogate(), seed=future_seed(scn.general.seed, 0)
    )


def _one_line_error(err: str, name: str, slot: int, fragment: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert f"planner '{name}', slot {slot} of {SCENARIO}: " in lines[0] and fragment in lines[0], lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("fn", sorted(BROKEN))
def test_a_broken_plugin_is_one_line_exit_3_in_plan_and_run(plugin, fn, tmp_path, capsys):
    name = f"{plugin}:{fn}"
    slot, fragment = BROKEN[fn]
    out = tmp_path / "plan.json"
    code = main(["plan", "--scenario", SCENARIO, "--planner", name, "--out", str(out)])
    err = capsys.readouterr().err
    if slot == 0:
        assert code == 3 and not out.exists()
        _one_line_error(err, name, 0, fragment)
    else:  # fails only in a later slot of a mission: its first slot plans
        assert code == 0 and json.loads(out.read_text())["sorties"]
    run = tmp_path / "run"
    code = main(["run", "--scenario", SCENARIO, "--planner", name, "--out", str(run)])
    err = capsys.readouterr().err
    assert code == 3 and not run.exists()
    _one_line_error("\n".join(x for x in err.splitlines() if "error:" in x), name, slot, fragment)
    assert not [x for x in err.splitlines() if "error:" not in x and ": slot " not in x]  # only progress besides


@pytest.mark.parametrize("fn", sorted(BROKEN))
def test_bench_keeps_going_with_failed_rows(plugin, fn, tmp_path, capsys):
    name = f"{plugin}:{fn}"
    slot, fragment = BROKEN[fn]
    out = tmp_path / "bench"
    code = main(
        [
            "bench",
            "--scenarios",
            SCENARIO,
            "--planners",
            f"greedy,{name}",
            "--seeds",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert code == 0, err
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    greedy = [r for r in rows if r["planner"] == "greedy"]
    mine = [r for r in rows if r["planner"] == name]
    assert [r["seed"] for r in greedy] == ["0", "1"] and all(r["failed"] == "False" and r["burn_cost"] for r in greedy)
    assert [r["seed"] for r in mine] == ["0", "1"]
    for r in mine:
        assert r["failed"] == "True" and r["burn_cost"] == "" and r["mission_cost"] == ""
        assert f"planner '{name}', slot {slot} of {SCENARIO}: " in r["error"] and fragment in r["error"]
    md = (out / "table1.md").read_text()
    assert f"| {SCENARIO} | greedy |" in md and "| 0 of 2 |" in md and "| 2 of 2 |" in md
    summary = {r["planner"]: r for r in csv.DictReader((out / "summary.csv").open())}
    assert summary["greedy"]["failed"] == "0" and summary["greedy"]["episodes"] == "2" and name not in summary
    warn = [x for x in err.splitlines() if "warning" in x]
    assert len(warn) == 1 and f"2 of 2 episodes of planner '{name}' failed" in warn[0]


def test_bench_counts_a_plugin_that_fails_some_episodes(tmp_path, monkeypatch, capsys):
    """A planner that fails in one scenario only: its rows there are failed, its other rows ran."""
    from pyroswarm.config import bundled_scenarios

    assert "forest20-a" in bundled_scenarios()
    fails_on_c = textwrap.dedent("""
        from pyroswarm.plan.planners import plan_greedy

        def picky(instance, *, time_limit, gap, seed):
            if instance.context.world.scenario.general.name == "forest20-c":
                raise RuntimeError("not this forest")
            return plan_greedy(instance)
    """)
    (tmp_path / "picky_plugin.py").write_text(fails_on_c)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "picky_plugin", raising=False)
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                f"forest20-a,{SCENARIO}",
                "--planners",
                "greedy,picky_plugin:picky",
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
    rows = {(r["scenario"], r["planner"]): r for r in csv.DictReader((out / "episodes.csv").open())}
    assert rows["forest20-a", "picky_plugin:picky"]["failed"] == "False"
    assert rows["forest20-a", "picky_plugin:picky"]["burn_cost"] == rows["forest20-a", "greedy"]["burn_cost"]
    assert rows[SCENARIO, "picky_plugin:picky"]["failed"] == "True"
    md = (out / "table1.md").read_text()
    over_all = md[md.index("### Over all") :]
    line = next(x for x in over_all.splitlines() if x.startswith("| picky_plugin:picky |"))
    assert [c.strip() for c in line.strip("|").split("|")][:3] == ["picky_plugin:picky", "1", "1"]


def test_a_claimed_objective_is_kept_and_re_scored(plugin, tmp_path, capsys):
    name = f"{plugin}:liar"
    assert main(["plan", "--scenario", SCENARIO, "--planner", name, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    inst = _instance()
    honest = plan_greedy(inst)
    assert out["claimed_objective"] == -1e9
    assert out["objective"] == pytest.approx(score(inst, honest.sorties).objective, rel=1e-12)
    assert out["objective"] > 0 and "claimed objective -1e+09" in out["reason"]
    assert main(["plan", "--scenario", SCENARIO, "--planner", "greedy", "--json"]) == 0
    built_in = json.loads(capsys.readouterr().out)
    assert built_in["claimed_objective"] == pytest.approx(built_in["objective"], rel=1e-12)
    assert built_in["reason"] == ""
    # a mission flies the plan, not the claim: the same episode as greedy's
    assert main(["run", "--scenario", SCENARIO, "--planner", name, "--out", str(tmp_path / "r")]) == 0
    a = run_episode(SCENARIO, "greedy").summary
    b = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert b["mission_cost"] == pytest.approx(a["mission_cost"], rel=1e-12) and b["planner"] == name


def test_check_result_re_scores_and_refuses_what_is_broken():
    inst = _instance()
    res = plan_greedy(inst)
    lie = PlanResult("lie", Status.OPTIMAL, list(res.sorties), objective=-5.0)
    got = check_result("lie", inst, lie)
    assert got.objective == pytest.approx(res.objective) and got.claimed_objective == -5.0
    assert lie.objective == -5.0  # the planner's own object is left as it was
    s0 = res.sorties[0]
    for sorties, fragment in [
        ([Sortie(s0.drone, s0.base, s0.cell, -1)], "order -1"),
        ([Sortie(s0.drone, s0.base, 1.5, 0)], "cell 1.5 is not an integer index"),
        ([Sortie(True, s0.base, s0.cell, 0)], "drone True is not an integer index"),
        ([(s0.drone, s0.base, s0.cell, 0)], "sortie 0 is a tuple"),
    ]:
        with pytest.raises(PlannerError, match=fragment):
            check_result("p", inst, PlanResult("p", Status.HEURISTIC, sorties))
    with pytest.raises(PlannerError, match="status 'great'"):
        check_result("p", inst, PlanResult("p", "great", []))
    with pytest.raises(PlannerError, match="objective inf"):
        check_result("p", inst, PlanResult("p", Status.HEURISTIC, [], objective=float("inf")))
    # numpy integers are indices too, and come back as ints
    np_plan = [Sortie(np.int64(s.drone), np.int32(s.base), np.int64(s.cell), np.int8(s.order)) for s in res.sorties]
    got = check_result("p", inst, PlanResult("p", Status.HEURISTIC, np_plan))
    assert got.sorties == res.sorties and all(type(s.cell) is int for s in got.sorties)


def test_solve_checks_a_function_and_names_it():
    inst = _instance()

    def partial(instance, *, time_limit, gap, seed):
        res = plan_greedy(instance)
        return PlanResult("partial", Status.HEURISTIC, res.sorties[:-1])  # one cell short of a drop

    wanted = int(inst.drops_needed[plan_greedy(inst).sorties[-1].cell])
    if wanted > 1:
        with pytest.raises(PlannerError, match=r"planner '.*partial': the plan breaks a rule: cell"):
            solve(inst, partial)
    with pytest.raises(SolverError, match=r"planner '.*boom': raised ValueError: no"):
        solve(inst, _boom)
    assert solve(inst, plan_greedy).sorties == plan_greedy(inst).sorties


def _boom(instance, *, time_limit, gap, seed):
    raise ValueError("no\nreally")


def test_run_episode_and_the_gym_policy_take_functions():
    def mine(instance, *, time_limit, gap, seed):
        return plan_greedy(instance)

    by_name = run_episode(SCENARIO, "greedy", 1).summary
    by_fn = run_episode(SCENARIO, mine, 1).summary
    assert by_fn["mission_cost"] == pytest.approx(by_name["mission_cost"], rel=1e-12)
    assert by_fn["planner"].endswith("mine") and by_fn["planner"] != "greedy"
    assert run_episode(SCENARIO, plan_greedy, 1).summary["planner"] == "greedy"  # a built-in by its name

    from pyroswarm.mission.gym import FireSwarmEnv, PlannerPolicy

    env = FireSwarmEnv(SCENARIO, sorties_per_drone=16)
    obs, _ = env.reset(seed=1)
    policy = PlannerPolicy(env, mine)
    done, total = False, 0.0
    while not done:
        obs, reward, term, trunc, _ = env.step(policy(obs))
        total += reward
        done = term or trunc
    assert -total == pytest.approx(by_name["mission_cost"], rel=1e-9) and not policy.last.over_time_limit

    def broken(instance, *, time_limit, gap, seed):
        return PlanResult("b", Status.HEURISTIC, [Sortie(99, 0, 0, 0)])

    env.reset(seed=1)
    with pytest.raises(PlannerError, match=rf"planner '.*broken', slot 0 of {SCENARIO}: sortie 0: drone index 99"):
        PlannerPolicy(env, broken)(None)


def test_overrun_threshold():
    limit = 2.0
    edge = OVERRUN_SHARE * limit + OVERRUN_GRACE_S
    assert not over_time_limit(edge, limit) and over_time_limit(edge + 1e-3, limit)
    assert not over_time_limit(limit, limit)


def test_a_planner_past_its_time_limit_is_flagged(plugin, tmp_path, capsys):
    """It sleeps past a tiny limit in slot 0 only: that slot is flagged, the others not."""
    run = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--scenario",
                SCENARIO,
                "--planner",
                f"{plugin}:slow_first_slot",
                "--time-limit",
                "0.01",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    slots = list(csv.DictReader((run / "slots.csv").open()))
    assert len(slots) > 1
    assert [r["over_time_limit"] for r in slots] == ["true"] + ["false"] * (len(slots) - 1)
    assert float(slots[0]["plan_wall_s"]) > OVERRUN_SHARE * 0.01 + OVERRUN_GRACE_S
    summary = json.loads((run / "summary.json").read_text())
    assert summary["slots_over_time_limit"] == 1
    assert main(["run", "--scenario", SCENARIO, "--planner", "greedy", "--out", str(tmp_path / "g")]) == 0
    assert json.loads((tmp_path / "g" / "summary.json").read_text())["slots_over_time_limit"] == 0
    capsys.readouterr()


RESUMABLE = '''
import os

from pyroswarm.plan.planners import plan_greedy


def once(instance, *, time_limit, gap, seed):
    """greedy, logging each episode's seed; fails in episode 1 and is interrupted in episode 2 while
    the environment says so."""
    episode = instance.context.seed
    if instance.context.slot == 0:
        with open(os.environ["PYROSWARM_TEST_LOG"], "a") as fh:
            fh.write(f"{episode}\\n")
    if os.environ.get("PYROSWARM_TEST_BREAK"):
        if episode == 1:
            raise RuntimeError("first time only")
        if episode == 2:
            raise KeyboardInterrupt
    return plan_greedy(instance)
'''


def test_a_resumed_bench_runs_its_failed_episodes_again(tmp_path, monkeypatch, capsys):
    (tmp_path / "resumable_plugin.py").write_text(textwrap.dedent(RESUMABLE))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "resumable_plugin", raising=False)
    log = tmp_path / "seeds.log"
    monkeypatch.setenv("PYROSWARM_TEST_LOG", str(log))
    monkeypatch.setenv("PYROSWARM_TEST_BREAK", "1")
    out = tmp_path / "bench"
    argv = [
        "bench",
        "--scenarios",
        SCENARIO,
        "--planners",
        "resumable_plugin:once",
        "--seeds",
        "3",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    assert main(argv) == 130 and not out.exists()
    journal = list(csv.DictReader((tmp_path / ".bench.pyroswarm-bench" / "episodes.csv").open()))
    assert [(r["seed"], r["failed"]) for r in journal] == [("0", "False"), ("1", "True")]
    assert "first time only" in journal[1]["error"]
    log.unlink()
    monkeypatch.delenv("PYROSWARM_TEST_BREAK")
    assert main(argv) == 0
    assert log.read_text().split() == ["1", "2"]  # the failed episode again, the kept one not
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert [(r["seed"], r["failed"]) for r in rows] == [("0", "False"), ("1", "False"), ("2", "False")]
    capsys.readouterr()
