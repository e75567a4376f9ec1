"""The vector entry point of FireSwarm-v0: N missions whose fire spreads in one batched engine step
fly exactly the episodes Gymnasium's own SyncVectorEnv flies, in every autoreset mode."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import pyroswarm  # noqa: F401  (registers the environment)
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import FireState
from pyroswarm.mission.gym import ENV_ID, FireSwarmEnv
from pyroswarm.mission.vector import FireSwarmVectorEnv
from pyroswarm.mission.world import build_world, ignite


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) and a.dtype == object:  # SAME_STEP's final_obs / final_info
        return a.shape == b.shape and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(np.asarray(a), np.asarray(b))


def _fly_both(scenario: str, n: int, steps: int, mode: AutoresetMode, seed: int = 5) -> int:
    """Step the batched and Gymnasium's sync vector env side by side on the same seeded random
    actions; return how many sub-episodes ended (so a test knows autoreset was exercised)."""
    batched = gymnasium.make_vec(ENV_ID, num_envs=n, scenario=scenario, autoreset_mode=mode)
    assert isinstance(batched, FireSwarmVectorEnv)
    sync = SyncVectorEnv([lambda: FireSwarmEnv(scenario)] * n, autoreset_mode=mode)
    ob, ib = batched.reset(seed=seed)
    os_, is_ = sync.reset(seed=seed)
    assert _same(ob, os_) and _same(ib, is_)
    rng = np.random.default_rng(seed)
    ended = 0
    for t in range(steps):
        a = rng.integers(0, batched.single_action_space.nvec, size=(n, *batched.single_action_space.shape))
        got, want = batched.step(a), sync.step(a)
        for k, (x, y) in enumerate(zip(got, want, strict=True)):
            assert _same(x, y), f"step {t}, item {k}"
        ended += int((got[2] | got[3]).sum())
    return ended


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_batched_spread_flies_the_sync_vector_envs_episodes(mode):
    """forest20-a has ROS noise, so every sub-env's fire differs; with autoreset the sub-envs drift to
    different fire periods, so the batch is split by period as well."""
    assert _fly_both("forest20-a", 4, 40, mode) >= 4


def test_a_random_scenario_per_env_is_stepped_on_its_own_engine():
    """Each env draws its own landscape (so its own engine); the episodes are still sync's."""
    _fly_both("random", 2, 6, AutoresetMode.NEXT_STEP, seed=11)  # (it asserts every step equal)
    env = FireSwarmVectorEnv(2, scenario="random")
    env.reset(seed=11)
    assert env.envs[0].mission.world.sim is not env.envs[1].mission.world.sim


def test_stacked_states_step_as_the_separate_ones():
    """The engine property the vector env rests on: simulations in one batch do not interact."""
    world = build_world(FireSwarmEnv("forest20-d").mission.scenario)
    states = [ignite(world, seed) for seed in (1, 2, 3)]
    together = FireState.stack(states)
    for _ in range(4):
        world.sim.step(together)
        for s in states:
            world.sim.step(s)
    for k, s in enumerate(states):
        one = together.take([k])
        for name in ("status", "progress", "hfi", "ignited_at"):
            assert np.array_equal(getattr(one, name), getattr(s, name)), name
        assert one.period == s.period


def test_stack_refuses_states_at_different_periods():
    world = build_world(FireSwarmEnv("forest20-a").mission.scenario)
    a, b = ignite(world, 1), ignite(world, 2)
    world.sim.step(b)
    with pytest.raises(ValueError, match="one period"):
        FireState.stack([a, b])


def test_disabled_autoreset_refuses_to_step_an_ended_env_and_bad_sizes_are_input_errors():
    env = FireSwarmVectorEnv(2, scenario="forest20-c", autoreset_mode=AutoresetMode.DISABLED)
    env.reset(seed=0)
    no_sortie = np.full((2, *env.single_action_space.shape), env.envs[0].k)
    for _ in range(env.envs[0].horizon):
        *_, term, trunc, _ = env.step(no_sortie)
        if (term | trunc).any():
            break
    assert (term | trunc).any()
    with pytest.raises(InputError, match="reset it"):
        env.step(no_sortie)
    with pytest.raises(InputError, match="num_envs"):
        FireSwarmVectorEnv(0, scenario="forest20-c")


def test_action_masks_stack_each_envs_masks():
    env = FireSwarmVectorEnv(3, scenario="forest20-b")
    env.reset(seed=2)
    masks = env.action_masks()
    assert masks.shape == (3, env.envs[0].action_masks().size)
    assert all(np.array_equal(masks[k], e.action_masks()) for k, e in enumerate(env.envs))
