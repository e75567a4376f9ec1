"""What every planner shares: whether there is anything to plan, greedy's whole-cell assignment, and
the polished start the SCIP planners begin from. Planner modules (`planners`, `ga`, `benders`,
`pyroswarm.mission.rollout`) import these from here, so no planner module imports another."""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.local import fits, improve_plan
from pyroswarm.plan.result import PlanResult, Sortie, Status, order_sorties


def nothing_to_do(name: str, inst: SlotInstance, reason: str, t0: float) -> PlanResult | None:
    """A valid empty plan (status nothing_to_do) when no drone can do anything this slot, saying why,
    else None. t0: the planner's start (perf_counter), for its runtime."""
    if inst.n_cells == 0:
        why = "no burning cell"
    elif not inst.available.any():
        why = "no drone is available"
    elif not inst.base_safe.any():
        why = "no base is outside the safe distance of the fire"
    elif not inst.usable().any():
        why = "no burning cell is reachable from a safe base"
    else:
        return None
    return PlanResult.from_plan(
        name, Status.NOTHING_TO_DO, inst, [], runtime_s=time.perf_counter() - t0, reason=reason or why
    )


def greedy_pairs(inst: SlotInstance, order: np.ndarray | None = None) -> list[tuple[int, int]]:
    """Greedy's whole-cell (drone, cell) pairs, cells taken nearest first or in `order` (cell indices)."""
    usable = inst.usable()
    d_drone = inst.dist_m[:, inst.drone_base]  # [I, L]
    near = np.where(usable, d_drone, np.inf).min(axis=1)
    loads: dict[int, list[int]] = {}
    pairs = []
    for i in np.argsort(near, kind="stable") if order is None else order:
        i = int(i)
        if not np.isfinite(near[i]):
            if order is None:
                break
            continue
        k = int(inst.drops_needed[i])
        ls = np.flatnonzero(usable[i])
        if ls.size < k:
            continue
        chosen = []
        for l in sorted(ls.tolist(), key=lambda l: (d_drone[i, l], len(loads.get(l, [])), l)):
            if fits(inst, l, [*loads.get(l, []), i]):
                chosen.append(l)
                if len(chosen) == k:
                    break
        if len(chosen) < k:
            continue
        for l in chosen:
            loads.setdefault(l, []).append(i)
            pairs.append((l, i))
    return pairs


def polished_start(inst: SlotInstance, time_limit: float = 5.0) -> list[Sortie]:
    """A feasible first incumbent for the SCIP planners: greedy's whole-cell plan (it respects C6)
    improved by the whole-cell local search of `pyroswarm.plan.local`."""
    greedy = order_sorties(inst, greedy_pairs(inst))  # the local search starts from greedy's sorties in this order
    return order_sorties(inst, improve_plan(inst, [(s.drone, s.cell) for s in greedy], time_limit=time_limit))
