"""Bad arguments to the Python API's public functions (`solve`, `get_planner`, `run_episode`,
`MissionEnv`, `FireSwarm-v0`, `PlannerPolicy`): each is an InputError of one line naming the
argument and the value given, before any work; good calls of every kind still work."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import pyroswarm
from pyroswarm.config import load_scenario
from pyroswarm.errors import InputError
from pyroswarm.mission.env import MissionEnv
from pyroswarm.mission.episode import run_episode
from pyroswarm.mission.gym import FireSwarmEnv, PlannerPolicy
from pyroswarm.plan.planners import get_planner, plan_greedy, solve
from pyroswarm.plan.result import PlanResult, Sortie

NAN, INF = float("nan"), float("inf")
SCENARIO_FILE = Path(pyroswarm.__file__).parent / "scenarios" / "forest20-a.toml"


@pytest.fixture(scope="module")
def env() -> MissionEnv:
    e = MissionEnv("forest20-a")
    e.reset(seed=0)
    return e


@pytest.fixture(scope="module")
def inst(env):
    return env.obs.instance


@pytest.fixture(scope="module")
def gym_env() -> FireSwarmEnv:
    return FireSwarmEnv("forest20-a")


def _one_line_naming(exc: pytest.ExceptionInfo, name: str) -> None:
    text = str(exc.value)
    assert "\n" not in text and name in text and "got" in text, text


# -- solve and get_planner --------------------------------------------------------------------------
SOLVE = [
    pytest.param({"instance": None}, "instance", id="instance-none"),
    pytest.param({"instance": 123}, "instance", id="instance-int"),
    pytest.param({"instance": "forest20-a"}, "instance", id="instance-str"),
    pytest.param({"instance": {"cells": []}}, "instance", id="instance-dict"),
    pytest.param({"planner": 123}, "planner", id="planner-int"),
    pytest.param({"planner": None}, "planner", id="planner-none"),
    pytest.param({"planner": ["greedy"]}, "planner", id="planner-list"),
    pytest.param({"planner": ""}, "planner", id="planner-empty"),
    pytest.param({"time_limit": NAN}, "time_limit", id="time_limit-nan"),
    pytest.param({"time_limit": INF}, "time_limit", id="time_limit-inf"),
    pytest.param({"time_limit": -INF}, "time_limit", id="time_limit--inf"),
    pytest.param({"time_limit": 0}, "time_limit", id="time_limit-zero"),
    pytest.param({"time_limit": -1.0}, "time_limit", id="time_limit-negative"),
    pytest.param({"time_limit": 1e8}, "time_limit", id="time_limit-huge"),
    pytest.param({"time_limit": "10"}, "time_limit", id="time_limit-str"),
    pytest.param({"time_limit": None}, "time_limit", id="time_limit-none"),
    pytest.param({"time_limit": True}, "time_limit", id="time_limit-bool"),
    pytest.param({"gap": NAN}, "gap", id="gap-nan"),
    pytest.param({"gap": -0.1}, "gap", id="gap-negative"),
    pytest.param({"gap": 1.0}, "gap", id="gap-one"),
    pytest.param({"gap": 2}, "gap", id="gap-two"),
    pytest.param({"gap": "0.1"}, "gap", id="gap-str"),
    pytest.param({"gap": None}, "gap", id="gap-none"),
    pytest.param({"seed": -1}, "seed", id="seed-negative"),
    pytest.param({"seed": 2**32}, "seed", id="seed-too-big"),
    pytest.param({"seed": 1.5}, "seed", id="seed-float"),
    pytest.param({"seed": 2.0}, "seed", id="seed-whole-float"),
    pytest.param({"seed": "3"}, "seed", id="seed-str"),
    pytest.param({"seed": None}, "seed", id="seed-none"),
    pytest.param({"seed": True}, "seed", id="seed-bool"),
    pytest.param({"seed": np.float64(2)}, "seed", id="seed-numpy-float"),
]


@pytest.mark.parametrize(("kw", "name"), SOLVE)
def test_solve_names_the_bad_argument(kw, name, inst):
    args = {"instance": inst, "planner": "greedy", **kw}
    instance, planner = args.pop("instance"), args.pop("planner")
    with pytest.raises(InputError, match=name) as exc:
        solve(instance, planner, **args)
    _one_line_naming(exc, name)


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(None, id="none"),
        pytest.param(3, id="int"),
        pytest.param("", id="empty"),
        pytest.param("   ", id="blank"),
        pytest.param(b"greedy", id="bytes"),
    ],
)
def test_get_planner_wants_a_name(name):
    with pytest.raises(InputError, match="planner") as exc:
        get_planner(name)
    _one_line_naming(exc, "planner")


def test_a_planner_that_is_not_a_function_is_refused_before_it_runs(inst):
    with pytest.raises(InputError, match="planner"):
        solve(inst, object())


# -- run_episode ------------------------------------------------------------------------------------
EPISODE = [
    pytest.param({"scenario": 123}, "scenario", id="scenario-int"),
    pytest.param({"scenario": None}, "scenario", id="scenario-none"),
    pytest.param({"scenario": 1.5}, "scenario", id="scenario-float"),
    pytest.param({"scenario": ["forest20-a"]}, "scenario", id="scenario-list"),
    pytest.param({"scenario": ""}, "scenario", id="scenario-empty"),
    pytest.param({"planner": 3}, "planner", id="planner-int"),
    pytest.param({"planner": None}, "planner", id="planner-none"),
    pytest.param({"seed": -1}, "seed", id="seed-negative"),
    pytest.param({"seed": 2**32}, "seed", id="seed-too-big"),
    pytest.param({"seed": 1.5}, "seed", id="seed-float"),
    pytest.param({"seed": "0"}, "seed", id="seed-str"),
    pytest.param({"seed": True}, "seed", id="seed-bool"),
    pytest.param({"time_limit": NAN}, "time_limit", id="time_limit-nan"),
    pytest.param({"time_limit": 0.0}, "time_limit", id="time_limit-zero"),
    pytest.param({"time_limit": -5}, "time_limit", id="time_limit-negative"),
    pytest.param({"time_limit": "30"}, "time_limit", id="time_limit-str"),
    pytest.param({"gap": 1.0}, "gap", id="gap-one"),
    pytest.param({"gap": NAN}, "gap", id="gap-nan"),
    pytest.param({"gap": -1}, "gap", id="gap-negative"),
    pytest.param({"surrogate": "other"}, "surrogate", id="surrogate-str"),
    pytest.param({"surrogate": 5}, "surrogate", id="surrogate-int"),
    pytest.param({"on_slot": 5}, "on_slot", id="on_slot-int"),
    pytest.param({"on_slot": "print"}, "on_slot", id="on_slot-str"),
    pytest.param({"options": [1]}, "options", id="options-list"),
    pytest.param({"options": {"x": 1, 2: 3}}, "options", id="options-int-key"),
    pytest.param({"options": "generations=5"}, "options", id="options-str"),
]


@pytest.mark.parametrize(("kw", "name"), EPISODE)
def test_run_episode_names_the_bad_argument(kw, name):
    args = {"scenario": "forest20-a", "planner": "greedy", "seed": 0, **kw}
    with pytest.raises(InputError, match=name) as exc:
        run_episode(args.pop("scenario"), args.pop("planner"), args.pop("seed"), **args)
    _one_line_naming(exc, name)


# -- MissionEnv -------------------------------------------------------------------------------------
MISSION = [
    pytest.param({"scenario": 123}, "scenario", id="scenario-int"),
    pytest.param({"scenario": None}, "scenario", id="scenario-none"),
    pytest.param({"scenario": b"forest20-a"}, "scenario", id="scenario-bytes"),
    pytest.param({"scenario": 1.0}, "scenario", id="scenario-float"),
    pytest.param({"surrogate": 3}, "surrogate", id="surrogate-int"),
    pytest.param({"surrogate": "x"}, "surrogate", id="surrogate-str"),
    pytest.param({"delivery_distribution": "gamma"}, "delivery_distribution", id="distribution-unknown"),
    pytest.param({"delivery_distribution": None}, "delivery_distribution", id="distribution-none"),
    pytest.param({"delivery_distribution": 3}, "delivery_distribution", id="distribution-int"),
]


@pytest.mark.parametrize(("kw", "name"), MISSION)
def test_mission_env_names_the_bad_argument(kw, name):
    args = {"scenario": "forest20-a", **kw}
    with pytest.raises(InputError, match=name) as exc:
        MissionEnv(args.pop("scenario"), **args)
    _one_line_naming(exc, name)


@pytest.mark.parametrize(
    "seed",
    [
        pytest.param(-1, id="negative"),
        pytest.param(1.5, id="float"),
        pytest.param("1", id="str"),
        pytest.param(2**32, id="too-big"),
        pytest.param(NAN, id="nan"),
    ],
)
def test_mission_env_reset_checks_the_seed(seed, env):
    with pytest.raises(InputError, match="seed") as exc:
        env.reset(seed=seed)
    _one_line_naming(exc, "seed")


@pytest.mark.parametrize(
    "plan",
    [
        pytest.param(None, id="none"),
        pytest.param(5, id="int"),
        pytest.param([1, 2], id="list-of-ints"),
        pytest.param("plan", id="str"),
        pytest.param({"sorties": []}, id="dict"),
    ],
)
def test_mission_env_step_checks_the_plan(plan):
    e = MissionEnv("forest20-a", surrogate=None)
    e.reset(seed=0)
    slot = e.slot
    with pytest.raises(InputError, match="plan") as exc:
        e.step(plan)
    _one_line_naming(exc, "plan")
    assert e.slot == slot  # nothing flown


# -- FireSwarm-v0 and PlannerPolicy -----------------------------------------------------------------
GYM = [
    pytest.param({"scenario": 123}, "scenario", id="scenario-int"),
    pytest.param({"scenario": None}, "scenario", id="scenario-none"),
    pytest.param({"scenario": 1.5}, "scenario", id="scenario-float"),
    pytest.param({"max_targets": 0}, "max_targets", id="max_targets-zero"),
    pytest.param({"max_targets": -1}, "max_targets", id="max_targets-negative"),
    pytest.param({"max_targets": 1.5}, "max_targets", id="max_targets-float"),
    pytest.param({"max_targets": "8"}, "max_targets", id="max_targets-str"),
    pytest.param({"max_targets": True}, "max_targets", id="max_targets-bool"),
    pytest.param({"max_targets": 10**6}, "max_targets", id="max_targets-huge"),
    pytest.param({"sorties_per_drone": 0}, "sorties_per_drone", id="sorties-zero"),
    pytest.param({"sorties_per_drone": 2.0}, "sorties_per_drone", id="sorties-float"),
    pytest.param({"sorties_per_drone": None}, "sorties_per_drone", id="sorties-none"),
    pytest.param({"sorties_per_drone": 10**4}, "sorties_per_drone", id="sorties-huge"),
]


@pytest.mark.parametrize(("kw", "name"), GYM)
def test_gymnasium_make_names_the_bad_argument(kw, name):
    with pytest.raises(InputError, match=name) as exc:
        gymnasium.make(pyroswarm.GYM_ENV_ID, **kw)
    _one_line_naming(exc, name)


@pytest.mark.parametrize(
    "mode", [pytest.param("human", id="human"), pytest.param(1, id="int"), pytest.param("rgb", id="unknown")]
)
def test_fire_swarm_env_checks_the_render_mode(mode):
    """(gymnasium.make looks at render_mode itself first; the class checks it for direct use.)"""
    with pytest.raises(InputError, match="render_mode") as exc:
        FireSwarmEnv("forest20-a", render_mode=mode)
    _one_line_naming(exc, "render_mode")


@pytest.mark.parametrize(
    "seed",
    [
        pytest.param(-1, id="negative"),
        pytest.param(1.5, id="float"),
        pytest.param("x", id="str"),
        pytest.param(2**32, id="too-big"),
    ],
)
def test_gym_reset_checks_the_seed(seed, gym_env):
    with pytest.raises(InputError, match="seed") as exc:
        gym_env.reset(seed=seed)
    _one_line_naming(exc, "seed")


POLICY = [
    pytest.param({"env": None}, "env", id="env-none"),
    pytest.param({"env": "forest20-a"}, "env", id="env-str"),
    pytest.param({"planner": 3}, "planner", id="planner-int"),
    pytest.param({"time_limit": NAN}, "time_limit", id="time_limit-nan"),
    pytest.param({"gap": 1}, "gap", id="gap-one"),
    pytest.param({"seed": -1}, "seed", id="seed-negative"),
]


@pytest.mark.parametrize(("kw", "name"), POLICY)
def test_planner_policy_names_the_bad_argument(kw, name, gym_env):
    args = {"env": gym_env, "planner": "greedy", **kw}
    with pytest.raises(InputError, match=name) as exc:
        PlannerPolicy(args.pop("env"), args.pop("planner"), **args)
    _one_line_naming(exc, name)


# -- good calls still work --------------------------------------------------------------------------
def test_solve_takes_every_good_kind_of_argument(inst):
    ref = solve(inst, "greedy")
    for kw in (
        {"time_limit": 1},
        {"time_limit": np.float64(0.5)},
        {"gap": 0},
        {"gap": 0.999},
        {"seed": 2**32 - 1},
        {"seed": np.int64(7)},
        {"seed": 0},
    ):
        assert solve(inst, "greedy", **kw).sorties == ref.sorties, kw
    assert isinstance(solve(inst, plan_greedy), PlanResult)  # a function as the planner


def test_run_episode_and_mission_env_take_names_files_and_loaded_scenarios(tmp_path):
    by_name = run_episode("forest20-a", "greedy", np.int64(1)).summary
    by_path = run_episode(SCENARIO_FILE, "greedy", 1, time_limit=5, gap=0).summary
    loaded = run_episode(load_scenario(str(SCENARIO_FILE)), "greedy", 1).summary
    from_env = run_episode(MissionEnv(SCENARIO_FILE), "greedy", 1, on_slot=lambda s: None, options={}).summary
    for other in (by_path, loaded, from_env):
        assert other["burned_cells"] == by_name["burned_cells"] and other["drops"] == by_name["drops"]
    assert by_name["seed"] == 1 and math.isfinite(by_name["mission_cost"])


def test_mission_env_step_takes_a_plan_or_a_list_of_sorties():
    e = MissionEnv("forest20-a", surrogate=None, delivery_distribution="normal")
    obs, _ = e.reset(seed=np.int64(3))
    res = solve(obs.instance, "greedy")
    assert all(isinstance(x, Sortie) for x in res.sorties)
    e.step(list(res.sorties))
    e.step(solve(e.obs.instance, "greedy"))
    assert e.slot == 2 or e.done


def test_gymnasium_make_takes_a_path_and_numpy_sizes():
    env = gymnasium.make(pyroswarm.GYM_ENV_ID, scenario=SCENARIO_FILE, max_targets=np.int64(8), sorties_per_drone=2)
    obs, info = env.reset(seed=np.int64(4))
    assert obs["targets"].shape == (8, 5) and info["episode_seed"] == 4
    env.close()
