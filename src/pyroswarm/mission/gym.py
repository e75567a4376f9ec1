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

from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pyroswarm import GYM_ENV_ID as ENV_ID  # registered by `import pyroswarm`
from pyroswarm.config import Scenario
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import NONFUEL
from pyroswarm.mission.env import MissionEnv, Observation
from pyroswarm.plan.result import PlanResult, Sortie

MAX_TARGETS = 100_000  # listed cells: a 316 x 316 grid burning whole
MAX_SORTIES = 1000  # choices per drone and slot
RANDOM = "random"
# the spaces of scenario="random": the random suite's largest grid, fleet and bases, and its horizon
RANDOM_FRAME = (100, 100, 50, 4, 12)
RESET_OPTIONS = ("scenario", "ignition")
IGNITION_STREAM = 3  # random ignitions draw from (episode seed, this): apart from every other draw
IGNITION_TRIES = 20


class FireSwarmEnv(gym.Env):
    """Gymnasium environment over `MissionEnv` (module docstring: spaces, reward, seeding)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        scenario: str | Path | Scenario = "forest20-a",
        *,
        max_targets: int = 64,
        sorties_per_drone: int = 4,
        render_mode: str | None = None,
        planner_features: bool = False,
        invalid_penalty: float = 0.0,
        random_ignition: bool = False,
    ):
        """scenario: a bundled name, a TOML file, a loaded Scenario, or "random" (a scenario drawn by
        the random suite's generator at every reset, from the reset's seed); max_targets: listed
        cells, an int in 1..MAX_TARGETS; sorties_per_drone: an int in 1..MAX_SORTIES; render_mode:
        None or "rgb_array"; planner_features: compute every slot's predictor epigraph and value of the
        future (what planners read, never the agent) at each step instead of only when `instance` is
        asked for; invalid_penalty: subtracted from the reward per dropped choice (>= 0);
        random_ignition: each reset ignites as many cells as the scenario has ignitions, drawn
        uniformly from its burnable cells by the reset's seed. A bad argument is an InputError naming
        it."""
        from pyroswarm import argcheck

        where = "FireSwarm-v0"
        max_targets = argcheck.integer(where, "max_targets", max_targets, 1, MAX_TARGETS)
        sorties_per_drone = argcheck.integer(where, "sorties_per_drone", sorties_per_drone, 1, MAX_SORTIES)
        argcheck.one_of(where, "render_mode", render_mode, (None, "rgb_array"))
        for key, flag in (("planner_features", planner_features), ("random_ignition", random_ignition)):
            if not isinstance(flag, bool):
                raise InputError(f"{where}: {key} must be True or False, got {argcheck.shown(flag)}")
        penalty = invalid_penalty
        if isinstance(penalty, bool) or not isinstance(penalty, int | float) or not np.isfinite(penalty) or penalty < 0:
            raise InputError(f"{where}: invalid_penalty must be a finite number >= 0, got {argcheck.shown(penalty)}")
        self.invalid_penalty = float(penalty)
        self.planner_features, self.random_ignition = planner_features, random_ignition
        self._random = isinstance(scenario, str) and scenario == RANDOM
        if self._random:
            self.mission = self._draw(0)
            self._scenario = self.mission.scenario
        else:
            self._scenario = argcheck.scenario(where, scenario)
            self.mission = MissionEnv(self._scenario, planner_features=planner_features)
        self._current = self._scenario  # the scenario self.mission flies
        self.render_mode = render_mode
        self.k, self.s = int(max_targets), int(sorties_per_drone)
        lsc, world = self.mission.world.landscape, self.mission.world
        # the frame the spaces are made for: a scenario given at reset must fit it
        if self._random:
            self.rows, self.cols, n, n_bases, self.horizon = RANDOM_FRAME
        else:
            self.rows, self.cols, n, n_bases = lsc.rows, lsc.cols, len(world.drone_base), len(world.base_rc)
            self.horizon = int(self.mission.scenario.general.horizon_slots)
        self.n_drones, self.n_bases = n, n_bases
        f32 = np.float32
        self.observation_space = spaces.Dict(
            {
                "fire": spaces.Box(0, 4, shape=(self.rows, self.cols), dtype=np.uint8),
                # bounds wide enough for any landscape and fire: row, col, drops, MW/m, km
                "targets": spaces.Box(
                    np.array([[0, 0, 0, 0, -1]] * self.k, dtype=f32),
                    np.array([[max(self.rows - 1, 1), max(self.cols - 1, 1), 1e4, 1e5, 1e4]] * self.k, dtype=f32),
                ),
                "target_mask": spaces.MultiBinary(self.k),
                # (a bound of at least 1 on the base index: a Box whose low equals its high is degenerate)
                "drones": spaces.Box(
                    np.zeros((n, 4), dtype=f32), np.array([[max(n_bases - 1, 1), 1, 1e4, 1]] * n, dtype=f32)
                ),
                "action_mask": spaces.MultiBinary((n, self.k + 1)),
                "slot": spaces.Discrete(self.horizon + 1),
            }
        )
        # one flat vector, drone-major: choice m of drone l is entry l * sorties_per_drone + m (what SB3's
        # PPO/A2C and sb3-contrib's MaskablePPO take as they are)
        self.action_space = spaces.MultiDiscrete(np.full(n * self.s, self.k + 1, dtype=np.int64))
        self._obs: Observation | None = None
        self._listed = np.zeros(0, dtype=np.int64)  # instance cell indices of the listed targets
        self._action_mask = np.zeros((n, self.k + 1), dtype=np.int8)
        self._paths: list = []  # the last slot's flown sorties, for render()
        self.dropped_per_drone = np.zeros(n, dtype=np.int64)  # the last step's dropped choices, per drone

    # -- scenarios and ignitions of an episode -------------------------------------------------------
    def _draw(self, episode: int) -> MissionEnv:
        """The mission of the random suite's scenario for episode seed `episode` (scenario 0 of suite
        `episode`), built while its drawn file exists."""
        import tempfile

        from pyroswarm.config import load_scenario
        from pyroswarm.mission.suite import draw_scenario

        drawn = draw_scenario(int(episode), 0)
        with tempfile.TemporaryDirectory(prefix="pyroswarm-gym-") as tmp:
            path = Path(tmp) / f"{drawn.name}.toml"
            path.write_text(drawn.toml)
            return MissionEnv(load_scenario(path), planner_features=self.planner_features)

    def _fit(self, scn: Scenario | MissionEnv) -> None:
        """Fly scenario `scn` (or the mission given) from this episode on: a new mission unless it is
        the current one; its grid, fleet, bases and horizon must fit the spaces (InputError naming
        the misfit)."""
        if scn is self._current:
            return
        mission = scn if isinstance(scn, MissionEnv) else MissionEnv(scn, planner_features=self.planner_features)
        scn = mission.scenario
        w, lsc = mission.world, mission.world.landscape
        have = (lsc.rows, lsc.cols, len(w.drone_base), len(w.base_rc), int(scn.general.horizon_slots))
        room = (self.rows, self.cols, self.n_drones, self.n_bases, self.horizon)
        names = ("rows", "cols", "drones", "bases", "horizon_slots")
        over = [f"{k} {h} > {r}" for k, h, r in zip(names, have, room, strict=True) if h > r]
        if over:
            raise InputError(
                f"FireSwarm-v0.reset: scenario {scn.general.name} does not fit this env's spaces "
                f"({', '.join(over)}); make an env for it instead"
            )
        self.mission, self._current = mission, scn

    def _draw_ignition(self, episode: int) -> list[int]:
        """As many burnable cells as the scenario has ignitions, no base on one, drawn by `episode`
        (a draw whose fire is out by detection is drawn again, up to IGNITION_TRIES times)."""
        from pyroswarm.mission.world import ignite

        world = self.mission.world
        lsc = world.landscape
        bases = {int(r) * lsc.cols + int(c) for r, c in world.base_rc}
        cells = np.array([i for i in np.flatnonzero(lsc.burnable) if int(i) not in bases])
        rng = np.random.default_rng([int(episode), IGNITION_STREAM])
        n = min(len(world.ignitions), len(cells))
        pick = list(world.ignitions)
        for _ in range(IGNITION_TRIES):
            pick = [int(c) + 1 for c in rng.choice(cells, size=n, replace=False)]
            if ignite(world, episode, pick).any_burning()[0]:
                break
        return pick

    # -- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: seed an int in 0..2**32-1 (the episode seed), or None to draw one.
        options (for this episode only): "scenario", a bundled name, TOML file or Scenario that fits
        the spaces; "ignition", a 1-based cell id or a list of them. Any other key is an InputError."""
        from pyroswarm import argcheck

        seed = argcheck.seed("FireSwarm-v0.reset", seed, allow_none=True)
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise InputError(f"FireSwarm-v0.reset: options must be a dict, got {argcheck.shown(options)}")
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
        if unknown:
            raise InputError(
                f"FireSwarm-v0.reset: unknown option(s) {', '.join(map(repr, unknown))}; "
                f"options are {', '.join(RESET_OPTIONS)}"
            )
        super().reset(seed=seed)
        episode = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        if "scenario" in options:
            self._fit(argcheck.scenario("FireSwarm-v0.reset", options["scenario"]))
        else:
            self._fit(self._draw(episode) if self._random else self._scenario)
        ignition = options.get("ignition")
        if ignition is None and self.random_ignition:
            ignition = self._draw_ignition(episode)
        self._obs, info = self.mission.reset(seed=episode, ignitions=ignition)
        self._paths = []
        return self._observation(), {**info, "episode_seed": episode, "scenario": self.mission.scenario.general.name}

    def step(self, action):
        """Fly the plan `action` stands for (flat [drones * sorties_per_drone], or [drones,
        sorties_per_drone]); info holds this slot's reward parts (`burn`, `bases`, `moves`: weight x
        quantity, their sum minus the reward less the penalty), the dropped choices and the running
        burn cost."""
        pending = self._fly(action)
        self.mission.world.sim.step(self.mission.state)
        return self._settle(pending)

    def _fly(self, action) -> tuple:
        """`step` up to the fire's spread (`MissionEnv.fly`); `_settle` after it."""
        if self._obs is None or self.mission.done:
            raise InputError("FireSwarm-v0: step() needs reset() first, and no step after the episode ended")
        sorties, per_drone = self.plan_of(np.asarray(action))
        self.dropped_per_drone = per_drone  # (the per-drone env reads it: each agent's own count)
        return self.mission.fly(sorties), int(per_drone.sum())

    def _settle(self, pending: tuple):
        flown, dropped = pending
        self._obs, reward, terminated, truncated, info = self.mission.settle(flown)
        out = info["outcome"]
        w = self.mission.scenario.objective
        burn_added = info["burn_cost"] - flown.before_cost
        penalty = self.invalid_penalty * dropped
        self._paths = out.paths
        info = {
            "burn_cost": info["burn_cost"],
            "burn_added": burn_added,
            "dropped": dropped,
            "invalid_penalty": penalty,
            "burn": w.burn * burn_added,
            "bases": w.base * out.bases_active,
            "moves": w.move * out.distance_m,
            "drops": out.drops,
            "quenched": out.quenched,
            "burning": info["burning"],
        }
        return self._observation(), float(reward) - penalty, bool(terminated), bool(truncated), info

    def action_masks(self) -> np.ndarray:
        """bool [drones * sorties_per_drone * (max_targets + 1)]: for each entry of the flat action in
        order, which of its max_targets + 1 values the mask allows (sb3-contrib's MaskablePPO layout
        for a MultiDiscrete space). Every choice of a drone shares the drone's row of `action_mask`."""
        return np.repeat(self._action_mask.astype(bool), self.s, axis=0).reshape(-1)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from pyroswarm.report.animation import colour_frames, frame_scale, reduce_states

        grid = self.mission.state.cells()[0][None]
        px, f = frame_scale(*grid.shape[1:], max_px=480)
        img = colour_frames(reduce_states(grid, f), px)[0].copy()
        world = self.mission.world
        at = np.bincount(world.drone_base, minlength=len(world.base_rc))
        return draw_fleet(img, world.base_rc, self._paths, world.landscape.rows, world.landscape.cols, at)

    # -- the mapping between arrays and plans ---------------------------------------------------------
    @property
    def instance(self):
        """The slot's full planning instance (`pyroswarm.plan.SlotInstance`), for planners used as
        policies (computed on first use in the slot unless planner_features)."""
        return None if self._obs is None else self.mission.planning_instance()

    def sorties(self, action: np.ndarray) -> tuple[list[Sortie], int]:
        """The plan an action (flat or [drones, sorties_per_drone]) stands for, and how many of its
        sortie choices were dropped."""
        plan, dropped = self.plan_of(action)
        return plan, int(dropped.sum())

    def plan_of(self, action: np.ndarray) -> tuple[list[Sortie], np.ndarray]:
        """`sorties`, with the dropped choices counted per drone (int [drones])."""
        if action.shape == (self.n_drones * self.s,):
            action = action.reshape(self.n_drones, self.s)
        if action.shape != (self.n_drones, self.s):
            raise InputError(
                f"FireSwarm-v0: action shape must be ({self.n_drones * self.s},) (or "
                f"{(self.n_drones, self.s)}), got {action.shape}"
            )
        inst = self._obs.instance
        mask = self._action_mask  # the observation's, as the agent saw it
        out: list[Sortie] = []
        # rows past the fleet (a smaller scenario than the spaces'): anything but "no sortie" is dropped
        dropped = (action != self.k).sum(axis=1).astype(np.int64)
        dropped[: inst.n_drones] = 0
        rows = action.tolist()
        for l in range(inst.n_drones):
            j = int(inst.drone_base[l])
            budget = inst.battery_range_m * inst.battery[l]
            seen: set[int] = set()
            for a in rows[l]:
                if a == self.k:
                    continue
                if not (0 <= a < self.k) or not mask[l, a] or int(self._listed[a]) in seen:
                    dropped[l] += 1
                    continue
                i = int(self._listed[a])
                leg = 2.0 * float(inst.dist_m[i, j])
                if leg > budget + 1e-6:
                    dropped[l] += 1
                    continue
                budget -= leg
                seen.add(i)
                out.append(Sortie(l, j, i, len(seen) - 1))
        return out, dropped

    def action_from_plan(self, plan: PlanResult | list[Sortie]) -> np.ndarray:
        """The (flat) action closest to a planner's plan: each drone's sorties in its order, as far as
        the listed targets and sorties_per_drone allow (what does not fit is left out)."""
        sorties = plan.sorties if isinstance(plan, PlanResult) else plan
        index = {int(i): k for k, i in enumerate(self._listed)}
        action = np.full((self.n_drones, self.s), self.k, dtype=np.int64)
        used = np.zeros(self.n_drones, dtype=np.int64)
        for x in sorted(sorties, key=lambda x: (x.drone, x.order)):
            k = index.get(int(x.cell))
            if k is not None and used[x.drone] < self.s:
                action[x.drone, used[x.drone]] = k
                used[x.drone] += 1
        return action.reshape(-1)

    def _mask(self) -> np.ndarray:
        inst = self._obs.instance
        mask = np.zeros((self.n_drones, self.k + 1), dtype=np.int8)
        mask[:, self.k] = 1
        if len(self._listed):
            usable = inst.usable()[self._listed]  # [K', L]
            one = 2.0 * inst.dist_m[self._listed][:, inst.drone_base] <= inst.battery_range_m * inst.battery[None, :]
            mask[: inst.n_drones, : len(self._listed)] = (usable & one).T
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
        targets[: len(order)] = np.stack(
            [
                cells // cols,
                cells % cols,
                inst.drops_needed[order],
                hfi / 1000.0,
                np.where(np.isfinite(near[order]), near[order] / 1000.0, -1.0),
            ],
            axis=1,
        )
        tmask = np.zeros(self.k, dtype=np.int8)
        tmask[: len(order)] = 1
        drones = np.zeros((self.n_drones, 4), dtype=np.float32)  # rows past the fleet stay 0
        drones[: inst.n_drones] = np.stack(
            [inst.drone_base, obs.battery, obs.busy_minutes, inst.base_safe[inst.drone_base]], axis=1
        )
        fire = np.full((self.rows, self.cols), NONFUEL, dtype=np.uint8)  # cells past the grid: non-fuel
        grid = obs.state.cells()[0]
        fire[: grid.shape[0], : grid.shape[1]] = grid
        self._action_mask = self._mask()
        return {
            "fire": fire,
            "targets": targets,
            "target_mask": tmask,
            "drones": drones,
            "action_mask": self._action_mask.copy(),
            "slot": int(obs.slot),
        }


def make_env(**kwargs) -> gym.Env:
    """What `gymnasium.make("pyroswarm/FireSwarm-v0", **kwargs)` builds: `FireSwarmEnv(**kwargs)` in a
    TimeLimit of the scenario's horizon (its own truncation comes at the same step), so that
    `env.spec.max_episode_steps` is the number of slots."""
    from gymnasium.wrappers import TimeLimit

    env = FireSwarmEnv(**kwargs)
    return TimeLimit(env, max_episode_steps=env.horizon)


make_env.metadata = FireSwarmEnv.metadata  # gymnasium.make reads the render modes from the entry point


SORTIE_RGB = (40, 110, 255)
BASE_RGB = (255, 255, 255)
DRONE_RGB = (20, 20, 20)


def draw_fleet(
    img: np.ndarray, base_rc: np.ndarray, paths: list, rows: int, cols: int, drones_at: np.ndarray | None = None
) -> np.ndarray:
    """The frame `img` (uint8 [H, W, 3] of a rows x cols grid) with each flown sortie of `paths` (base
    row, col, cell row, col, dropped) as a line from its base to its cell ending in a drop mark, and
    each base as a white square holding one dark dot per drone based there (`drones_at`: the count
    per base). Drawn with numpy on the frame (a matplotlib figure per step would cost more than the
    step itself)."""
    h, w = img.shape[:2]
    sy, sx = h / rows, w / cols

    def centre(r: float, c: float) -> tuple[float, float]:
        return (r + 0.5) * sy, (c + 0.5) * sx

    def box(y: float, x: float, half: float, rgb) -> None:
        y0, y1 = int(max(0, np.floor(y - half))), int(min(h, np.ceil(y + half)))
        x0, x1 = int(max(0, np.floor(x - half))), int(min(w, np.ceil(x + half)))
        img[y0:y1, x0:x1] = rgb

    for br, bc, cr, cc, _ in paths:
        (y0, x0), (y1, x1) = centre(br, bc), centre(cr, cc)
        n = int(max(abs(y1 - y0), abs(x1 - x0))) + 1
        ys = np.clip(np.round(np.linspace(y0, y1, n)).astype(int), 0, h - 1)
        xs = np.clip(np.round(np.linspace(x0, x1, n)).astype(int), 0, w - 1)
        img[ys, xs] = SORTIE_RGB
        box(y1, x1, max(1.0, 0.3 * min(sy, sx)), SORTIE_RGB)
    half = max(2.0, 0.6 * min(sy, sx))
    for j, (r, c) in enumerate(np.asarray(base_rc).reshape(-1, 2)):
        y, x = centre(r, c)
        box(y, x, half + 1, DRONE_RGB)
        box(y, x, half, BASE_RGB)
        k = 0 if drones_at is None else int(drones_at[j])
        side = int(np.ceil(np.sqrt(k))) if k else 0
        for m in range(k):  # the base's drones as a small grid of dots inside its square
            dy, dx = divmod(m, side)
            box(
                y - half + (dy + 0.5) * 2 * half / side,
                x - half + (dx + 0.5) * 2 * half / side,
                max(0.5, 0.35 * half / side),
                DRONE_RGB,
            )
    return img


def masked_random(env: gym.Env, rng: np.random.Generator) -> Callable[[dict], np.ndarray]:
    """A baseline policy: every choice drawn uniformly from what the observation's action mask
    allows its drone (the flat action; seeded by `rng`)."""
    s = env.unwrapped.s

    def act(obs: dict) -> np.ndarray:
        return np.concatenate([rng.choice(np.flatnonzero(row), size=s) for row in obs["action_mask"]])

    return act


def mean_return(env: gym.Env, policy: Callable[[dict], np.ndarray], seeds) -> float:
    """The mean return of `policy` (observation -> action) over one episode per seed of `seeds`."""
    total = 0.0
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        done = False
        while not done:
            obs, reward, term, trunc, _ = env.step(policy(obs))
            total += reward
            done = term or trunc
    return total / len(seeds)


class PlannerPolicy:
    """A pyroswarm planner, by name or as a function, as a policy of `FireSwarmEnv`: `policy(obs)`
    plans the env's current slot and returns the matching action (`FireSwarmEnv.action_from_plan`).
    The planner sees the slot's full instance, so this is the baseline a learned policy has to beat.
    Its plan is checked and re-scored first (`pyroswarm.plan.checked`): a broken one is a PlannerError
    naming the planner, the slot and the scenario; `last` is the latest call's `Checked` (result,
    wall-clock seconds, whether it overran the time limit)."""

    def __init__(
        self,
        env: gym.Env,
        planner: str | Callable = "greedy",
        *,
        time_limit: float = 30.0,
        gap: float = 1e-3,
        seed: int = 0,
    ):
        from pyroswarm import argcheck
        from pyroswarm.plan.checked import resolve

        where = "PlannerPolicy"
        if not isinstance(getattr(env, "unwrapped", None), FireSwarmEnv):
            raise InputError(f"{where}: env must be a FireSwarm-v0 environment, got {argcheck.shown(env)}")
        self.env = env.unwrapped
        self.planner, self.label = resolve(where, planner)
        self.time_limit = argcheck.time_limit(where, time_limit)
        self.gap, self.seed = argcheck.gap(where, gap), argcheck.seed(where, seed)
        self.last = None

    def __call__(self, obs: dict | None = None) -> np.ndarray:
        from pyroswarm.plan.checked import run_checked

        m = self.env.mission
        self.last = run_checked(
            self.planner,
            self.label,
            self.env.instance,
            time_limit=self.time_limit,
            gap=self.gap,
            seed=self.seed,
            where=f", slot {m.slot} of {m.scenario.general.name}",
        )
        return self.env.action_from_plan(self.last.result)


__all__ = ["ENV_ID", "FireSwarmEnv", "PlannerPolicy", "draw_fleet", "make_env", "masked_random", "mean_return"]
