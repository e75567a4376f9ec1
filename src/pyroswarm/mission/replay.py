"""A run folder's episode replayed to one of its slots, for `pyroswarm plan --run DIR --slot K`.

The folder's scenario.toml, its seed (summary.json) and every planned sortie (sorties.csv) fix the
episode: the mission draws its delivery times and ROS noise from the seed, and the physics follows
from the plans, so flying the recorded plans again reaches the same fire, fleet and slot. Each
replayed slot is checked against slots.csv (the burning cells it started from), so a folder written
by a pyroswarm whose physics differ is an error, not a silent other slot.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from pyroswarm.errors import InputError


def _read_csv(path: Path) -> list[dict]:
    try:
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    except OSError as exc:
        raise InputError(
            f"{path}: cannot read it ({exc.strerror}); --run needs a folder `pyroswarm run` wrote"
        ) from None


def replay_to_slot(run: str | Path, slot: int, *, planner_features: bool = True):
    """MissionEnv of run folder `run`'s episode at the start of slot `slot` (its recorded plans flown
    for the slots before): (env, the run's summary). InputError naming the file or key when the folder
    is not a whole run folder, the slot is not one the episode planned, or the replay departs from it."""
    from pyroswarm.config import load_scenario
    from pyroswarm.mission.env import MissionEnv
    from pyroswarm.plan.result import Sortie

    run = Path(run)
    if not run.is_dir():
        raise InputError(f"--run {run}: not a folder (expected a run folder of `pyroswarm run`)")
    try:
        summary = json.loads((run / "summary.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{run / 'summary.json'}: cannot read it ({type(exc).__name__})") from None
    slots = _read_csv(run / "slots.csv")
    if not 0 <= slot < len(slots):
        raise InputError(f"--slot: the episode of {run} planned slots 0..{len(slots) - 1}, got {slot}")
    by_slot: dict[int, list[dict]] = {}
    for row in _read_csv(run / "sorties.csv"):
        by_slot.setdefault(int(row["slot"]), []).append(row)
    env = MissionEnv(load_scenario(run / "scenario.toml"), planner_features=planner_features)
    obs, _ = env.reset(seed=int(summary["seed"]))
    for k in range(slot + 1):
        if obs.instance.n_cells != int(slots[k]["burning"]):
            raise InputError(
                f"{run}: replaying its plans, slot {k} starts with {obs.instance.n_cells} burning "
                f"cells, slots.csv says {slots[k]['burning']} (written by another pyroswarm?)"
            )
        if k == slot:
            break
        inst = obs.instance
        base = {name: j for j, name in enumerate(inst.base_names)}
        index = {int(c): i for i, c in enumerate(inst.cells)}
        plan = []
        for row in by_slot.get(k, []):
            cell = int(row["cell"]) - 1  # sorties.csv names cells by their 1-based Cell2Fire id
            if cell not in index or row["base"] not in base:
                raise InputError(
                    f"{run / 'sorties.csv'}: slot {k} has a sortie to cell {row['cell']} from base "
                    f"{row['base']}, which the replayed slot does not have"
                )
            plan.append(Sortie(int(row["drone"]), base[row["base"]], index[cell], int(row["order"])))
        obs, *_ = env.step(plan)
    return env, summary


__all__ = ["replay_to_slot"]
