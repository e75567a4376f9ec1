"""The one Planner contract and the one PlanResult every planner returns, so reports never branch on the planner."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from pyroswarm.plan.instance import SlotInstance


class Status(StrEnum):
    OPTIMAL = "optimal"
    TIME_LIMIT = "time_limit"
    FEASIBLE = "feasible"
    HEURISTIC = "heuristic"
    NOTHING_TO_DO = "nothing_to_do"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class Sortie:
    """Drone `drone` flies from base `base` to burning cell index `cell` (into `SlotInstance.cells`),
    drops, and returns; `order` is its place among the drone's sorties in the slot (0 first)."""

    drone: int
    base: int
    cell: int
    order: int


@dataclass
class PlanResult:
    """A planner's answer. objective = burn + base + move (T1); predicted_burn = C_t+1. Once checked
    (`pyroswarm.plan.checked`), objective and its parts are our own `score` of the sorties and
    claimed_objective is what the planner said (None on a result no check has seen)."""

    planner: str
    status: Status
    sorties: list[Sortie] = field(default_factory=list)
    objective: float = 0.0
    burn: float = 0.0
    base: float = 0.0
    move: float = 0.0
    predicted_burn: float = 0.0
    gap: float | None = None
    dual_bound: float | None = None
    runtime_s: float = 0.0
    reason: str = ""
    claimed_objective: float | None = None

    @classmethod
    def from_plan(
        cls,
        planner: str,
        status: Status,
        inst: SlotInstance,
        sorties: list[Sortie],
        *,
        runtime_s: float = 0.0,
        gap: float | None = None,
        dual_bound: float | None = None,
        reason: str = "",
    ) -> PlanResult:
        """The result of a plan, its objective and parts from `score` (so they cannot disagree with
        the plan): the one way the built-in planners build one."""
        parts = score(inst, sorties)
        return cls(
            planner,
            status,
            list(sorties),
            parts.objective,
            parts.burn,
            parts.base,
            parts.move,
            parts.predicted_burn,
            gap=gap,
            dual_bound=dual_bound,
            runtime_s=runtime_s,
            reason=reason,
        )

    def to_json(self, inst: SlotInstance) -> dict:
        return {
            "planner": self.planner,
            "status": str(self.status),
            "objective": self.objective,
            "claimed_objective": self.claimed_objective,
            "objective_parts": {"burn": self.burn, "base": self.base, "move": self.move},
            "predicted_burn": self.predicted_burn,
            "gap": self.gap,
            "dual_bound": self.dual_bound,
            "runtime_s": self.runtime_s,
            "reason": self.reason,
            "sorties": [
                {
                    "drone": s.drone,
                    "base": inst.base_names[s.base],
                    "cell": int(inst.cells[s.cell]) + 1,
                    "order": s.order,
                }
                for s in self.sorties
            ],
        }


def order_sorties(inst: SlotInstance, pairs: list[tuple[int, int]]) -> list[Sortie]:
    """Sorties from (drone, cell) pairs, each drone's in increasing distance, so its farthest is last
    (the one that need not return: the choice that minimizes its slot time)."""
    out = []
    by_drone: dict[int, list[int]] = {}
    for l, i in pairs:
        by_drone.setdefault(int(l), []).append(int(i))
    for l in sorted(by_drone):
        j = int(inst.drone_base[l])
        cells = sorted(by_drone[l], key=lambda i: (inst.dist_m[i, j], i))
        out += [Sortie(l, j, i, k) for k, i in enumerate(cells)]
    return out


def quenched(inst: SlotInstance, drops: np.ndarray) -> np.ndarray:
    """float [I] y: 1 where a cell gets all the drops it needs (whole-cell quenching), else 0."""
    return (np.asarray(drops) >= inst.drops_needed).astype(np.float64)


def burn_value(inst: SlotInstance, y: np.ndarray) -> tuple[float, float]:
    """(burn part of the objective before omega_1, the predictor's C_t+1) for quench decisions y [I]."""
    c = inst.epigraph.value(y) if inst.epigraph is not None else 0.0
    const, coef = inst.linear_burn()
    return c + const + float(coef @ y), c


@dataclass(frozen=True)
class Score:
    """The objective (T1) of a plan and its parts: objective = burn + base + move."""

    burn: float
    base: float
    move: float
    objective: float
    predicted_burn: float


def score(inst: SlotInstance, sorties: list[Sortie]) -> Score:
    """Objective (T1) parts of a plan: burn = omega_1 (C_t+1(y) + the linear terms of
    `SlotInstance.linear_burn`), y_i = 1 for each cell that gets all ceil(g_i) drops (partial drops put
    nothing out and count for nothing), base = omega_2 x active bases, move = 2 omega_3 x total one-way
    distance. predicted_burn is the predictor's C_t+1 alone."""
    drops = np.zeros(inst.n_cells)
    for s in sorties:
        drops[s.cell] += 1
    total, c = burn_value(inst, quenched(inst, drops))
    w = inst.weights
    bases = {s.base for s in sorties}
    dist = float(sum(inst.dist_m[s.cell, s.base] for s in sorties))
    burn, base, move = w.burn * total, w.base * len(bases), 2.0 * w.move * dist
    return Score(burn, base, move, burn + base + move, c)
