"""The per-drone PettingZoo environment: PettingZoo's own API test, and the same mission as the
single-agent FireSwarm-v0 for the same joint actions."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pyroswarm.mission.gym import FireSwarmEnv  # noqa: E402
from pyroswarm.mission.marl import parallel_env  # noqa: E402


@pytest.mark.parametrize("scenario", ["forest20-a", "forest20-b", "sub40-two-fronts", "random"])
def test_passes_pettingzoos_parallel_api_test(scenario):
    from pettingzoo.test import parallel_api_test

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*reset options 'options' ignored")  # the test's own option
        parallel_api_test(parallel_env(scenario=scenario), num_cycles=40)


def test_one_agent_per_drone_flies_the_single_agent_mission():
    multi, single = parallel_env("forest20-d", max_targets=8), FireSwarmEnv("forest20-d", max_targets=8)
    obs, infos = multi.reset(seed=6)
    ref, _ = single.reset(seed=6)
    assert multi.agents == [f"drone_{l}" for l in range(single.n_drones)]
    rng = np.random.default_rng(6)
    done = False
    while not done:
        for a in multi.agents:
            l = int(a.split("_")[1])
            assert np.array_equal(obs[a]["mask"], ref["action_mask"][l])
            assert np.array_equal(obs[a]["drone"], ref["drones"][l]) and np.array_equal(obs[a]["fire"], ref["fire"])
            assert all(np.array_equal(m, ref["action_mask"][l]) for m in infos[a]["action_mask"])
        joint = rng.integers(0, 9, size=(single.n_drones, single.s))
        joint[0] = single.k  # drone 0 is left out of the actions: it stays at its base
        actions = {a: joint[int(a.split("_")[1])] for a in multi.agents if a != "drone_0"}
        obs, rewards, terms, truncs, infos = multi.step(actions)
        ref, r, term, trunc, info = single.step(joint)
        assert set(rewards.values()) == {r}  # the team's reward, to every agent
        assert set(terms.values()) == {term} and set(truncs.values()) == {trunc}
        assert sum(i["dropped"] for i in infos.values()) == info["dropped"]
        done = term or trunc
    assert multi.agents == []


def test_unknown_reset_options_warn_and_known_ones_apply():
    env = parallel_env("random")
    with pytest.warns(UserWarning, match="'colour' ignored"):
        env.reset(seed=2, options={"colour": "red"})
    env.reset(seed=2, options={"scenario": "forest20-a"})
    assert env.env.mission.scenario.general.name == "forest20-a"
