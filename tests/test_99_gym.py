"""The Gymnasium environment pyroswarm/FireSwarm-v0: Gymnasium's own checker, seeding, the mapping
between actions and plans, and registration on `import pyroswarm`."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest

import pyroswarm  # noqa: F401  (registers the environment)
from pyroswarm.errors import InputError
from pyroswarm.mission.episode import run_episode
from pyroswarm.mission.gym import ENV_ID, FireSwarmEnv, PlannerPolicy


def test_passes_gymnasiums_checker_with_warnings_as_errors():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_ID, scenario="forest20-a", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    frame = env.unwrapped.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8


def test_registration_works_whichever_is_imported_first():
    for first, second in (("pyroswarm", "gymnasium"), ("gymnasium", "pyroswarm")):
        code = (f"import {first}, {second}\n"
                f"env = gymnasium.make('{ENV_ID}', scenario='forest20-c')\n"
                f"print(env.reset(seed=1)[1]['episode_seed'])")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        assert out.strip() == "1", (first, second)


def test_seeding_follows_gymnasium():
    env = FireSwarmEnv("forest20-c")
    a, info_a = env.reset(seed=7)
    assert info_a["episode_seed"] == 7
    b, _ = env.reset(seed=7)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    seeds = [env.reset()[1]["episode_seed"] for _ in range(3)]
    assert len(set(seeds)) == 3  # without a seed, the next episodes differ...
    env2 = FireSwarmEnv("forest20-c")
    env2.reset(seed=7)
    assert [env2.reset()[1]["episode_seed"] for _ in range(3)] == seeds  # ...and follow from the first seed


def test_a_planner_as_policy_replays_the_planners_episode():
    """With room for every sortie, a planner's actions fly exactly the episode `pyroswarm run` flies."""
    env = FireSwarmEnv("forest20-a", sorties_per_drone=16)
    obs, _ = env.reset(seed=2)
    policy = PlannerPolicy(env, "greedy")
    done, total, dropped = False, 0.0, 0
    while not done:
        obs, reward, term, trunc, info = env.step(policy(obs))
        total += reward
        dropped += info["dropped"]
        done = term or trunc
    ref = run_episode("forest20-a", "greedy", 2).summary
    assert dropped == 0
    assert info["burn_cost"] == pytest.approx(ref["burn_cost"])
    assert -total == pytest.approx(ref["mission_cost"], rel=1e-9)


def test_masked_repeated_and_empty_choices_are_dropped_and_counted():
    env = FireSwarmEnv("forest20-a", max_targets=8, sorties_per_drone=3)
    obs, _ = env.reset(seed=1)
    mask, n_targets = obs["action_mask"], int(obs["target_mask"].sum())
    k = env.action_space.nvec[0, 0] - 1  # "no sortie"
    action = np.full(env.action_space.shape, k)
    good = [(l, t) for l in range(mask.shape[0]) for t in range(n_targets) if mask[l, t]]
    l, t = good[0]
    action[l] = [t, t, k]  # the repeat is dropped
    if n_targets < 8:
        action[(l + 1) % mask.shape[0], 0] = 7  # an empty target slot
    sorties, dropped = env.sorties(action)
    assert [(s.drone, s.cell) for s in sorties] == [(l, int(env._listed[t]))]
    assert dropped == 1 + (n_targets < 8)
    with pytest.raises(InputError, match="action shape"):
        env.sorties(np.zeros((2, 2), dtype=np.int64))


def test_observation_lists_the_nearest_cells_first():
    env = FireSwarmEnv("sub40-two-fronts", max_targets=5)
    obs, _ = env.reset(seed=0)
    inst = env.instance
    assert inst.n_cells > 5 and obs["target_mask"].sum() == 5
    km = obs["targets"][:, 4]
    assert np.all(np.diff(km) >= 0)
    safe = np.flatnonzero(inst.base_safe)
    assert km[-1] <= np.sort(inst.dist_m[:, safe].min(axis=1))[5] / 1000.0 + 1e-6
    fire = obs["fire"]
    for row, col in obs["targets"][:, :2].astype(int):
        assert fire[row, col] == 1  # each listed cell is burning


def test_the_example_training_loop_runs(capsys):
    """examples/gym_cem.py, the loop docs/missions.md shows, on one tiny iteration."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "gym_cem.py"
    spec = importlib.util.spec_from_file_location("gym_cem", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--scenario", "forest20-c", "--iterations", "1", "--population", "2", "--episodes", "1"])
    out = capsys.readouterr().out
    assert "random (masked)" in out and "greedy planner" in out and "CEM final mean" in out
