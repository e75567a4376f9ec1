"""One closed-loop episode: a planner (a name from the registry, or a function) drives `MissionEnv`
slot by slot, each slot's plan checked and re-scored first (`pyroswarm.plan.checked`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from pyroswarm.config import Scenario
from pyroswarm.fire.engine import BURNING
from pyroswarm.fire.landscape import Landscape
from pyroswarm.mission.env import MissionEnv, SlotOutcome
from pyroswarm.plan.checked import resolve, run_checked
from pyroswarm.predict.export import ConvexSurrogate

SUMMARY_KEYS = (
    "scenario",
    "planner",
    "seed",
    "extinguished",
    "rounds",
    "burned_cells",
    "value_lost",
    "burn_cost",
    "moves",
    "moves_m",
    "drops",
    "sorties_overrun",
    "battery_swaps",
    "solve_time_s",
    "status",
)
# Planner options a mission passes by default (`run_episode(options=...)` adds or overrides them): the
# GA runs on a generation budget, its time limit only a cap, so that one seed gives one episode.
MISSION_OPTIONS: dict[str, dict] = {"ga": {"generations": 60}}
TIMING_KEYS = ("solve_time_s", "wall_time_s", "slots_over_time_limit")  # differ between runs of the same seed


@dataclass
class PlannedSlot(SlotOutcome):
    """A slot of an episode (a row of slots.csv): what happened (`SlotOutcome`), and whether the
    planner's call overran its time limit (`pyroswarm.plan.checked.over_time_limit`, by our clock)."""

    over_time_limit: bool = False
    plan_wall_s: float = 0.0

    @classmethod
    def of(cls, outcome: SlotOutcome, *, over_time_limit: bool, plan_wall_s: float) -> PlannedSlot:
        return cls(
            **{f.name: getattr(outcome, f.name) for f in fields(SlotOutcome)},
            over_time_limit=over_time_limit,
            plan_wall_s=plan_wall_s,
        )


@dataclass
class Episode:
    summary: dict
    slots: list[SlotOutcome]
    frames: np.ndarray  # uint8 [n_slots + 1, rows, cols]: the fire at each observation, then at the end
    base_rc: np.ndarray
    scenario: Scenario | None = None  # as resolved (scenario.toml of the run folder)
    landscape: Landscape | None = None  # its grid's size and place (episode.geojson)


def run_episode(
    scenario: Scenario | str | Path | MissionEnv,
    planner: str | Callable,
    seed: int | None = None,
    *,
    time_limit: float = 30.0,
    gap: float = 1e-3,
    surrogate: ConvexSurrogate | None | str = "default",
    on_slot: Callable[[SlotOutcome], None] | None = None,
    options: dict | None = None,
) -> Episode:
    """Run one episode of a scenario (a name, a file, a loaded Scenario, or a MissionEnv already built
    from one) with a planner given by name (`get_planner`) or as a function (the summary names it as
    `pyroswarm.plan.checked.planner_label` does); `on_slot` is called after every slot (progress).
    Every slot's plan is checked and re-scored before it flies: a planner that raises, returns no
    well-formed PlanResult or breaks a rule is a PlannerError naming it, the slot and the scenario.
    `options`: keyword arguments for the planner each slot, on top of `MISSION_OPTIONS` (the GA's
    generation budget). seed: an int in 0..2**32-1, or None for the scenario's; time_limit: seconds
    per slot, finite, > 0; gap: relative, in [0, 1). A bad argument is an InputError naming it."""
    import time

    from pyroswarm import argcheck

    where = "run_episode"
    t0 = time.perf_counter()
    scenario = argcheck.scenario(where, scenario, also=(MissionEnv,), also_text=" or a MissionEnv")
    seed = argcheck.seed(where, seed, allow_none=True)
    time_limit = argcheck.time_limit(where, time_limit)
    gap = argcheck.gap(where, gap)
    if not isinstance(scenario, MissionEnv):
        argcheck.surrogate(where, surrogate)
    argcheck.callable_or_none(where, "on_slot", on_slot)
    options = argcheck.options(where, options)
    plan_fn, label = resolve(where, planner)
    options = {**MISSION_OPTIONS.get(label, {}), **options}
    env = scenario if isinstance(scenario, MissionEnv) else MissionEnv(scenario, surrogate)
    scn = env.scenario
    obs, _ = env.reset(seed=seed)
    frames = [obs.state.cells()[0].copy()]
    slots: list[SlotOutcome] = []
    done = env.done
    cost = 0.0
    while not done:
        got = run_checked(
            plan_fn,
            label,
            obs.instance,
            time_limit=time_limit,
            gap=gap,
            seed=env.seed + obs.slot,
            options=options,
            where=f", slot {obs.slot} of {scn.general.name}",
        )
        obs, reward, terminated, truncated, info = env.step(got.result)
        cost -= reward
        slot = PlannedSlot.of(info["outcome"], over_time_limit=got.over_time_limit, plan_wall_s=got.wall_s)
        slots.append(slot)
        frames.append(obs.state.cells()[0].copy())
        done = terminated or truncated
        if on_slot is not None:
            on_slot(slot)
    burned = env.ever_burned()
    value = env.world.landscape.value.reshape(burned.shape)
    extinguished = env.burning_now == 0
    cell = env.world.landscape.cell_size_m
    moves_m = float(sum(s.distance_m for s in slots))
    summary = {
        "scenario": scn.general.name,
        "planner": label,
        "seed": env.seed,
        "extinguished": bool(extinguished),
        "rounds": len(slots) if extinguished else None,
        "burned_cells": int(burned.sum()),
        # the value of the cells that ever ignited (quenched ones included), summed from the map: by
        # definition burn_cost, which MissionEnv charges (landscape.value: 1 a cell unless values say)
        "value_lost": float(value[burned].sum()),
        "burn_cost": env.burn_cost(),
        "moves": moves_m / cell,
        "moves_m": moves_m,
        "drops": int(sum(s.drops for s in slots)),
        "sorties_overrun": int(sum(s.overrun for s in slots)),
        "battery_swaps": int(sum(s.swaps for s in slots)),
        "solve_time_s": [s.solve_time_s for s in slots],
        "status": [s.status for s in slots],
        # more than the documented core keys
        "slots": len(slots),
        "horizon_slots": int(scn.general.horizon_slots),
        "burning_at_detection": int((frames[0] == BURNING).sum()),
        "quenched_cells": int(sum(s.quenched for s in slots)),
        "sorties": int(sum(s.sorties_flown for s in slots)),
        # slots whose planner call overran its time limit (slots.csv's over_time_limit)
        "slots_over_time_limit": int(sum(s.over_time_limit for s in slots)),
        "drones": int(len(env.world.drone_base)),
        "valued_cells": int((value > 1).sum()),  # cells worth more than an ordinary one, and those that burned
        "valued_cells_burned": int(((value > 1) & burned).sum()),
        # what every planner minimizes, realised: burn x burn cost added after detection + base x bases
        # used per slot + move x metres flown (minus the sum of MissionEnv's rewards)
        "mission_cost": cost,
        "wall_time_s": time.perf_counter() - t0,
    }
    return Episode(summary, slots, np.stack(frames), env.world.base_rc.copy(), scn, env.world.landscape)
