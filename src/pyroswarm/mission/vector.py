"""N FireSwarm-v0 missions stepped together: `gymnasium.make_vec("pyroswarm/FireSwarm-v0", num_envs=N)`.

Gymnasium's `SyncVectorEnv` steps its envs one after another, each through its own fire engine. Here
the N envs share one landscape and engine (and its rate tables), and each step's fire spread runs as
one batched engine step over every mission at the same fire period, instead of N steps of one. The rest
of a step (checking and flying each plan, each slot's instance and observation) is per env, as before.
Every env's episode is the one a single `FireSwarmEnv` with the same seed and actions flies: the
engine's batch members do not interact (tests/test_99_vector.py checks it against `SyncVectorEnv`).

With `scenario="random"` each env flies its own drawn landscape, so only envs that share one are
batched together.
"""

from __future__ import annotations

from collections import defaultdict
from copy import deepcopy

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import concatenate, iterate

from pyroswarm.errors import InputError
from pyroswarm.fire.engine import FireState
from pyroswarm.mission.gym import FireSwarmEnv


class FireSwarmVectorEnv(SyncVectorEnv):
    """`num_envs` copies of `FireSwarmEnv(**kwargs)` (each with its own TimeLimit-free truncation at
    the scenario's horizon), their fire spread batched; otherwise a `SyncVectorEnv` (same spaces,
    reset, autoreset modes, `call`, `render`)."""

    def __init__(
        self,
        num_envs: int = 1,
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        **kwargs,
    ):
        from pyroswarm import argcheck

        num_envs = argcheck.integer("FireSwarm-v0 vector env", "num_envs", num_envs, 1, 4096)
        kwargs.pop("max_episode_steps", None)  # what make_vec passes from the spec: ours is the horizon's
        first = FireSwarmEnv(**kwargs)

        def later() -> FireSwarmEnv:
            env = FireSwarmEnv(**kwargs)
            if not env._random:  # one landscape: one engine and its rate tables for all
                env.mission.world = first.mission.world
            return env

        super().__init__([lambda: first] + [later] * (num_envs - 1), copy=copy, autoreset_mode=autoreset_mode)

    def step(self, actions):
        """As `SyncVectorEnv.step`: each env's plan is flown, then the fire of every env that stepped
        spreads, in one engine step per (engine, fire period), then each env's slot is settled."""
        infos: dict = {}
        mode = self.autoreset_mode
        pending: dict[int, tuple] = {}
        for i, action in enumerate(iterate(self.action_space, actions)):
            if mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                self._env_obs[i], env_info = self.envs[i].reset()
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
                infos = self._add_info(infos, env_info, i)
            else:
                if mode == AutoresetMode.DISABLED and self._autoreset_envs[i]:
                    raise InputError(
                        f"FireSwarm-v0 vector env: env {i} ended; reset it (options reset_mask) "
                        "before stepping it with autoreset_mode DISABLED"
                    )
                pending[i] = self.envs[i]._fly(action)
        self._spread([self.envs[i].mission for i in pending])
        for i, flown in pending.items():
            env = self.envs[i]
            (self._env_obs[i], self._rewards[i], self._terminations[i], self._truncations[i], env_info) = env._settle(
                flown
            )
            if mode == AutoresetMode.SAME_STEP and (self._terminations[i] or self._truncations[i]):
                infos = self._add_info(infos, {"final_obs": self._env_obs[i], "final_info": env_info}, i)
                self._env_obs[i], env_info = env.reset()
            infos = self._add_info(infos, env_info, i)
        self._observations = concatenate(self.single_observation_space, self._env_obs, self._observations)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return (
            deepcopy(self._observations) if self.copy else self._observations,
            np.copy(self._rewards),
            np.copy(self._terminations),
            np.copy(self._truncations),
            infos,
        )

    @staticmethod
    def _spread(missions: list) -> None:
        """One engine step for each group of missions sharing an engine and a fire period."""
        groups: dict[tuple[int, int], list] = defaultdict(list)
        for m in missions:
            groups[id(m.world.sim), m.state.period].append(m)
        for group in groups.values():
            sim = group[0].world.sim
            if len(group) == 1:
                sim.step(group[0].state)
                continue
            together = FireState.stack([m.state for m in group])
            sim.step(together)
            for k, m in enumerate(group):
                m.state = together.take([k])

    def action_masks(self) -> np.ndarray:
        """bool [num_envs, flat action entries x (max_targets + 1)]: each env's `action_masks()`."""
        return np.stack([env.action_masks() for env in self.envs])


def make_vec_env(num_envs: int = 1, **kwargs) -> FireSwarmVectorEnv:
    """What `gymnasium.make_vec("pyroswarm/FireSwarm-v0", num_envs=N, **kwargs)` builds by default (its
    vectorization_mode "vector_entry_point"); `vectorization_mode="sync"` still gives Gymnasium's own."""
    return FireSwarmVectorEnv(num_envs, **kwargs)


__all__ = ["FireSwarmVectorEnv", "make_vec_env"]
