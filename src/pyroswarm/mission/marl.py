"""The mission with one agent per drone: a PettingZoo `ParallelEnv` over `FireSwarmEnv`
(docs/missions.md, "Learning").

    from pyroswarm.mission.marl import parallel_env
    env = parallel_env(scenario="forest20-a")
    obs, infos = env.reset(seed=0)
    actions = {a: env.action_space(a).sample(mask=infos[a]["action_mask"]) for a in env.agents}
    obs, rewards, terminations, truncations, infos = env.step(actions)

- **Agents**: `drone_0` .. `drone_{n-1}`, the scenario's drones in fleet order. All act at once, every
  slot; an agent left out of `actions` stays at its base.
- **Action** of an agent: its own row of FireSwarm-v0's action, `sorties_per_drone` choices of a
  listed target (or `max_targets`, "no sortie"): MultiDiscrete([max_targets + 1] * sorties_per_drone).
  The drones' choices are flown together as one plan, with FireSwarm-v0's rules (what its mask
  forbids is dropped and counted).
- **Observation** of an agent (Dict): the shared picture (`fire`, `targets`, `target_mask`, `drones`,
  `slot`, as FireSwarm-v0's), its own row of `drones` as `drone`, and its own mask row as `mask`
  (int8 [max_targets + 1], 1 where it may bomb that target; the last, "no sortie", always 1).
- **infos[agent]["action_mask"]**: the same mask as `action_space(agent).sample(mask=...)` takes it
  (one row per choice); `infos[agent]["dropped"]`: this agent's dropped choices of the last slot.
- **Reward**: the team's, minus the slot's mission cost, to every agent (they share one objective).
  When the mission ends every agent is terminated (nothing burns) or truncated (the horizon) at once.
- **reset(options=)** takes FireSwarm-v0's options (scenario, ignition); PettingZoo's own API test
  passes an arbitrary key, so an unknown one is a warning here, not an error.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

try:
    from pettingzoo import ParallelEnv
except ImportError:  # an optional dependency: say how to get it
    raise ImportError("pyroswarm.mission.marl needs PettingZoo: pip install 'pyroswarm[rl]'") from None

from pyroswarm.config import Scenario
from pyroswarm.mission.gym import RESET_OPTIONS, FireSwarmEnv


class FireSwarmParallel(ParallelEnv):
    """One agent per drone over `FireSwarmEnv` (module docstring)."""

    metadata = {"name": "pyroswarm_fireswarm_v0", "render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, scenario: str | Path | Scenario = "forest20-a", **kwargs):
        """scenario and keyword arguments as `FireSwarmEnv` takes them."""
        self.env = FireSwarmEnv(scenario, **kwargs)
        self.render_mode = self.env.render_mode
        self.possible_agents = [f"drone_{l}" for l in range(self.env.n_drones)]
        self.agents: list[str] = []
        self._fire = None
        self._index = {a: l for l, a in enumerate(self.possible_agents)}
        shared = self.env.observation_space.spaces
        k = self.env.k
        drone = shared["drones"]
        self._obs_space = spaces.Dict(
            {
                "fire": shared["fire"],
                "targets": shared["targets"],
                "target_mask": shared["target_mask"],
                "drones": drone,
                "slot": shared["slot"],
                "drone": spaces.Box(drone.low[0], drone.high[0], dtype=drone.dtype),
                "mask": spaces.MultiBinary(k + 1),
            }
        )
        self._act_space = {
            a: spaces.MultiDiscrete(np.full(self.env.s, k + 1, dtype=np.int64)) for a in self.possible_agents
        }
        self._obs_spaces = {a: self._obs_space for a in self.possible_agents}

    def observation_space(self, agent: str) -> spaces.Space:  # the same object every call, as PettingZoo asks
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_space[agent]

    def _split(self, obs: dict, dropped: np.ndarray) -> tuple[dict, dict]:
        self._fire = obs["fire"]
        out, infos = {}, {}
        for a in self.agents:
            l = self._index[a]
            row = obs["action_mask"][l]
            out[a] = {
                "fire": obs["fire"],
                "targets": obs["targets"],
                "target_mask": obs["target_mask"],
                "drones": obs["drones"],
                "slot": obs["slot"],
                "drone": obs["drones"][l],
                "mask": row.copy(),
            }
            infos[a] = {"action_mask": tuple(row.copy() for _ in range(self.env.s)), "dropped": int(dropped[l])}
        return out, infos

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
        if unknown:
            warnings.warn(
                f"FireSwarm parallel env: reset options {', '.join(map(repr, unknown))} ignored; "
                f"it takes {', '.join(RESET_OPTIONS)}",
                stacklevel=2,
            )
            for key in unknown:
                options.pop(key)
        obs, _ = self.env.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return self._split(obs, np.zeros(self.env.n_drones, dtype=np.int64))

    def step(self, actions: dict[str, np.ndarray]):
        env = self.env
        joint = np.full((env.n_drones, env.s), env.k, dtype=np.int64)
        for a, act in actions.items():
            joint[self._index[a]] = np.asarray(act, dtype=np.int64).reshape(env.s)
        obs, reward, terminated, truncated, info = env.step(joint)
        dropped = env.dropped_per_drone  # each agent's own, on the observation it acted on
        live = list(self.agents)
        out, infos = self._split(obs, dropped)
        for a in live:
            infos[a].update({key: info[key] for key in ("burn", "bases", "moves", "burn_cost")})
        rewards = dict.fromkeys(live, float(reward))
        terms = dict.fromkeys(live, bool(terminated))
        truncs = dict.fromkeys(live, bool(truncated))
        if terminated or truncated:
            self.agents = []
        return out, rewards, terms, truncs, infos

    def render(self):
        return self.env.render()

    def state(self) -> np.ndarray:
        """The fire (uint8 [rows, cols], FireSwarm-v0's `fire`): what every agent sees in common."""
        return self._fire

    def close(self):
        self.env.close()


def parallel_env(scenario: str | Path | Scenario = "forest20-a", **kwargs) -> FireSwarmParallel:
    """The per-drone PettingZoo environment of `scenario` (keyword arguments as `FireSwarmEnv`)."""
    return FireSwarmParallel(scenario, **kwargs)


__all__ = ["FireSwarmParallel", "parallel_env"]
