"""The mission as a real Gymnasium environment, `pyroswarm/FireSwarm-v0` (docs/missions.md, "Learning").

`MissionEnv` takes any plan a planner can make; a learning agent needs fixed-size arrays. So:

- **Action**: for each drone, up to `sorties_per_drone` choices, each the index of one of the slot's
  `max_targets` listed cells, or `max_targets` for "no sortie" (MultiDiscrete, shape
  [drones, sorties_per_drone]). A drone flies its chosen cells in that order. Choices the action mask
  forbids (busy drone, unsafe base, a path over the fire, an empty target slot), repeats of a cell by
  the same drone, and sorties past the drone's battery are dropped (counted in `info["dropped"]`); the
  rest is a plan `MissionEnv` checks and flies. A cell is put out only if it gets all the drops it
  needs (`targets[:, 2]`), from distinct drones or not.
- **Observation** (Dict):
  - `fire`: uint8 [rows, cols], the cell states: 0 unburned, 1 burning, 2 burned out, 3 put out
    (quenched), 4 non-fuel;
  - `targets`: float32 [max_targets, 5], per listed burning cell: row, column, drops it needs, head
    fire intensity (MW/m), distance to the nearest safe base (km); zero rows past the last;
  - `target_mask`: int8 [max_targets], 1 for a real listed cell;
  - `drones`: float32 [drones, 4], per drone: home base index, battery left (0..1), minutes of this slot
    it is still busy, 1 if its base is safe;
  - `action_mask`: int8 [drones, max_targets + 1], 1 where the drone may bomb that target (the last
    column, "no sortie", is always 1);
  - `slot`: int, the slot index.
  The listed cells are the `max_targets` burning cells nearest to a safe base (ties by cell id), in
  that order, so index 0 is the nearest.
- **Reward**: minus the slot's realised mission cost (`MissionEnv.step`). `terminated` when no cell
  burns, `truncated` at the scenario's horizon.
- **Seeding** (Gymnasium's rules): `reset(seed=s)` runs the mission of episode seed s (the same fire and
  draws as `pyroswarm run --seed s`) and seeds `np_random`; `reset()` without a seed draws the next
  episode seed from `np_random`, so successive episodes differ.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pyroswarm import GYM_ENV_ID as ENV_ID  # registered by `import pyroswarm`
from pyroswarm.config import Scenario
from pyroswarm.errors import InputError
from pyroswarm.mission.env import MissionEnv, Observation
from pyroswarm.plan.result import PlanResult, Sortie

MAX_TARGETS = 100_000  # listed cells: a 316 x 316 grid burning whole
MAX_SORTIES = 1000  # choices per drone and slot


class FireSwarmEnv(gym.Env):
    """Gymnasium environment over `MissionEnv` (module docstring: spaces, reward, seeding)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, scenario: str | Path | Scenario = "forest20-a", *, max_targets: int = 64,
                 sorties_per_drone: int = 4, render_mode: str | None = None):
        """scenario: a bundled name, a TOML file or a loaded Scenario; max_targets: listed cells, an
        int in 1..MAX_TARGETS; sorties_per_drone: an int in 1..MAX_SORTIES; render_mode: None or
        "rgb_array". A bad argument is an InputError naming it."""
        from pyroswarm import argcheck

        where = "FireSwarm-v0"
        max_targets = argcheck.integer(where, "max_targets", max_targets, 1, MAX_TARGETS)
        sorties_per_drone = argcheck.integer(where, "sorties_per_drone", sorties_per_drone, 1, MAX_SORTIES)
        argcheck.one_of(where, "render_mode", render_mode, (None, "rgb_array"))
        self.mission = MissionEnv(argcheck.scenario(where, scenario))
        self.render_mode = render_mode
        self.k, self.s = int(max_targets), int(sorties_per_drone)
        lsc = self.mission.world.landscape
        n = len(self.mission.world.drone_base)
        horizon = int(self.mission.scenario.general.horizon_slots)
        self.n_drones = n
        f32 = np.float32
        self.observation_space = spaces.Dict({
            "fire": spaces.Box(0, 4, shape=(lsc.rows, lsc.cols), dtype=np.uint8),
            # bounds wide enough for any landscape and fire: row, col, drops, MW/m, km
            "targets": spaces.Box(np.array([[0, 0, 0, 0, -1]] * self.k, dtype=f32),
                                  np.array([[lsc.rows - 1, lsc.cols - 1, 1e4, 1e5, 1e4]] * self.k, dtype=f32)),
            "target_mask": spaces.MultiBinary(self.k),
            "drones": spaces.Box(np.zeros((n, 4), dtype=f32),
                                 np.array([[len(self.mission.world.base_rc) - 1, 1, 1e4, 1]] * n, dtype=f32)),
            "action_mask": spaces.MultiBinary((n, self.k + 1)),
            "slot": spaces.Discrete(horizon + 1),
        })
        self.action_space = spaces.MultiDiscrete(np.full((n, self.s), self.k + 1, dtype=np.int64))
        self._obs: Observation | None = None
        self._listed = np.zeros(0, dtype=np.int64)  # instance cell indices of the listed targets
        self._action_mask = np.zeros((len(self.mission.world.drone_base), self.k + 1), dtype=np.int8)

    # -- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: seed an int in 0..2**32-1 (the episode seed), or None to draw one."""
        from pyroswarm import argcheck

        seed = argcheck.seed("FireSwarm-v0.reset", seed, allow_none=True)
        super().reset(seed=seed)
        episode = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self._obs, info = self.mission.reset(seed=episode)
        return self._observation(), {**info, "episode_seed": episode}

    def step(self, action):
        if self._obs is None or self.mission.done:
            raise InputError("FireSwarm-v0: step() needs reset() first, and no step after the episode ended")
        sorties, dropped = self.sorties(np.asarray(action))
        self._obs, reward, terminated, truncated, info = self.mission.step(sorties)
        info = {"burn_cost": info["burn_cost"], "dropped": dropped, "drops": info["outcome"].drops,
                "quenched": info["outcome"].quenched, "burning": self.mission.burning_now}
        return self._observation(), float(reward), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from pyroswarm.report.animation import colour_frames, frame_scale, reduce_states

        grid = self.mission.state.cells()[0][None]
        px, f = frame_scale(*grid.shape[1:], max_px=480)
        return colour_frames(reduce_states(grid, f), px)[0]

    # -- the mapping between arrays and plans ---------------------------------------------------------
    @property
    def instance(self):
        """The slot's planning instance (`pyroswarm.plan.SlotInstance`), for planners used as policies."""
        return None if self._obs is None else self._obs.instance

    def sorties(self, action: np.ndarray) -> tuple[list[Sortie], int]:
        """The plan an action stands for, and how many of its sortie choices were dropped."""
        if action.shape != (self.n_drones, self.s):
            raise InputError(f"FireSwarm-v0: action shape must be {(self.n_drones, self.s)}, got {action.shape}")
        inst = self._obs.instance
        mask = self._action_mask  # the observation's, as the agent saw it
        out: list[Sortie] = []
        dropped = 0
        for l in range(self.n_drones):
            j = int(inst.drone_base[l])
            budget = inst.battery_range_m * inst.battery[l]
            seen: set[int] = set()
            for a in (int(v) for v in action[l]):
                if a == self.k:
                    continue
                if not (0 <= a < self.k) or not mask[l, a] or int(self._listed[a]) in seen:
                    dropped += 1
                    continue
                i = int(self._listed[a])
                leg = 2.0 * float(inst.dist_m[i, j])
                if leg > budget + 1e-6:
                    dropped += 1
                    continue
                budget -= leg
                seen.add(i)
                out.append(Sortie(l, j, i, len(seen) - 1))
        return out, dropped

    def action_from_plan(self, plan: PlanResult | list[Sortie]) -> np.ndarray:
        """The action closest to a planner's plan: each drone's sorties in its order, as far as the
        listed targets and sorties_per_drone allow (what does not fit is left out)."""
        sorties = plan.sorties if isinstance(plan, PlanResult) else plan
        index = {int(i): k for k, i in enumerate(self._listed)}
        action = np.full((self.n_drones, self.s), self.k, dtype=np.int64)
        used = np.zeros(self.n_drones, dtype=np.int64)
        for x in sorted(sorties, key=lambda x: (x.drone, x.order)):
            k = index.get(int(x.cell))
            if k is not None and used[x.drone] < self.s:
                action[x.drone, used[x.drone]] = k
                used[x.drone] += 1
        return action

    def _mask(self) -> np.ndarray:
        inst = self._obs.instance
        mask = np.zeros((self.n_drones, self.k + 1), dtype=np.int8)
        mask[:, self.k] = 1
        if len(self._listed):
            usable = inst.usable()[self._listed]  # [K', L]
            one = 2.0 * inst.dist_m[self._listed][:, inst.drone_base] <= inst.battery_range_m * inst.battery[None, :]
            mask[:, : len(self._listed)] = (usable & one).T
        return mask

    def _observation(self) -> dict:
        obs = self._obs
        inst = obs.instance
        safe = np.flatnonzero(inst.base_safe)
        near = inst.dist_m[:, safe].min(axis=1) if len(safe) else np.full(inst.n_cells, np.inf)
        order = np.lexsort((inst.cells, near))[: self.k]
        self._listed = order.astype(np.int64)
        cols = self.mission.world.landscape.cols
        targets = np.zeros((self.k, 5), dtype=np.float32)
        cells = inst.cells[order]
        hfi = obs.state.intensity()[0].reshape(-1)[cells]
        targets[: len(order)] = np.stack([cells // cols, cells % cols, inst.drops_needed[order], hfi / 1000.0,
                                          np.where(np.isfinite(near[order]), near[order] / 1000.0, -1.0)], axis=1)
        tmask = np.zeros(self.k, dtype=np.int8)
        tmask[: len(order)] = 1
        drones = np.stack([inst.drone_base, obs.battery, obs.busy_minutes,
                           inst.base_safe[inst.drone_base]], axis=1).astype(np.float32)
        fire = obs.state.cells()[0].astype(np.uint8)
        self._action_mask = self._mask()
        return {"fire": fire, "targets": targets, "target_mask": tmask, "drones": drones,
                "action_mask": self._action_mask.copy(), "slot": int(obs.slot)}


class PlannerPolicy:
    """A pyroswarm planner as a policy of `FireSwarmEnv`: `policy(obs)` plans the env's current slot
    and returns the matching action (`FireSwarmEnv.action_from_plan`). The planner sees the slot's
    full instance, so this is the baseline a learned policy has to beat."""

    def __init__(self, env: gym.Env, planner: str = "greedy", *, time_limit: float = 30.0, gap: float = 1e-3,
                 seed: int = 0):
        from pyroswarm import argcheck
        from pyroswarm.plan.planners import get_planner

        where = "PlannerPolicy"
        if not isinstance(getattr(env, "unwrapped", None), FireSwarmEnv):
            raise InputError(f"{where}: env must be a FireSwarm-v0 environment, got {argcheck.shown(env)}")
        self.env = env.unwrapped
        self.planner = get_planner(argcheck.planner_name(where, planner))
        self.time_limit = argcheck.time_limit(where, time_limit)
        self.gap, self.seed = argcheck.gap(where, gap), argcheck.seed(where, seed)

    def __call__(self, obs: dict | None = None) -> np.ndarray:
        plan = self.planner(self.env.instance, time_limit=self.time_limit, gap=self.gap, seed=self.seed)
        return self.env.action_from_plan(plan)


__all__ = ["ENV_ID", "FireSwarmEnv", "PlannerPolicy"]
