"""`benders`: the slot model solved by Benders decomposition over base activation (Algorithm 1).

Master: which bases open (b). Subproblem: given b, the sortie assignment x with the robust chance
constraint, solved by SCIP's branch-and-cut (`solve_slot` with b fixed); its value Q(b) is the burn
and move part of the objective. Two kinds of cut bound Q from below in the master:

- From the subproblem's continuous relaxation (`relaxation_cut`): Q(b) >= Q_LP(b) >= v + g'(b - b_bar),
  the LP's value and dual subgradient at b_bar. They are cheap (one LP), so a first phase adds them
  until the master's eta meets the relaxation, before any integer subproblem is solved, and every
  integer subproblem adds one more at its b.
- Integer L-shaped (Laporte and Louveaux 1993) with the monotone strengthening: Q can only fall when
  more bases open, so Q(all safe bases) is a global lower bound L, and after evaluating a base set S_k,
  eta >= Q(S_k) - (Q(S_k) - L) * sum_{j not in S_k} b_j holds for every b and is tight at every subset
  of S_k. These make the method exact.

The loop stops when the master's bound meets the best plan found, so `benders` reaches the optimum of
`mip-ccro` (within the subproblems' gap).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from pyroswarm.plan.feasibility import nothing_to_do, polished_start
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Status
from pyroswarm.plan.scip import relaxation_cut, solve_master, solve_slot

RELAXATION_ROUNDS = 20


def lshaped_cut(q: float, lower: float, bset: np.ndarray) -> tuple[float, np.ndarray]:
    """(a0, a) of eta >= q - (q - lower) sum_{j not in S} b_j."""
    return q, np.where(bset, 0.0, -(q - lower))


def lp_cut(inst: SlotInstance, b_bar: np.ndarray) -> tuple[float, np.ndarray]:
    """(a0, a) of eta >= v + g'(b - b_bar) from the continuous relaxation at b_bar."""
    v, g = relaxation_cut(inst, b_bar.astype(np.float64))
    return v - float(g @ b_bar), g


def plan_benders(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:

    t0 = time.perf_counter()
    empty = nothing_to_do("benders", inst, "", t0)
    if empty is not None:
        return empty
    w_base = inst.weights.base
    safe = inst.base_safe.copy()

    def left():
        return max(0.05, time_limit - (time.perf_counter() - t0))

    evaluated: dict[bytes, PlanResult] = {}

    def sub(bset: np.ndarray) -> tuple[float, float, PlanResult]:
        """(Q primal, Q dual bound, plan) at bases bset. Q is the x part: the plan may leave some of S
        unused, but SCIP's bound counts the base cost of all of S (b is fixed)."""
        key = bset.tobytes()
        if key not in evaluated:
            start = polished_start(replace(inst, base_safe=inst.base_safe & bset), time_limit=0.25 * left())
            evaluated[key] = solve_slot(
                inst, "benders", chance=True, time_limit=left(), gap=gap, seed=seed, fixed_bases=bset, start=start
            )
        res = evaluated[key]
        q = res.burn + res.move
        q_dual = q if res.dual_bound is None else min(q, res.dual_bound - w_base * int(bset.sum()))
        return q, q_dual, res

    # The subproblems stop at the gap, so the cuts use their dual bounds, which bound Q for certain.
    _, lower, best = sub(safe)
    best_total = best.objective
    cuts = [lp_cut(inst, safe)]  # eta >= lower is eta's bound in the master
    tol = max(1e-9, gap) * max(1.0, abs(best_total))
    # Phase 1: cuts from the relaxation only, while they still raise the master's eta.
    lp_rounds = 0
    for _ in range(RELAXATION_ROUNDS):
        if time.perf_counter() - t0 > time_limit:
            break
        bset, bound, eta = solve_master(w_base, safe, lower, cuts, time_limit=left())
        a0, a = lp_cut(inst, bset)
        lp_rounds += 1
        if a0 + float(a @ bset) <= eta + 1e-6 * max(1.0, abs(eta)):
            break
        cuts.append((a0, a))
    # Phase 2: integer subproblems with the L-shaped cuts (and one relaxation cut each).
    bound = -np.inf
    status = Status.OPTIMAL
    iterations = 1
    while True:
        if time.perf_counter() - t0 > time_limit:
            status = Status.TIME_LIMIT
            break
        bset, bound, _ = solve_master(w_base, safe, lower, cuts, time_limit=left())
        if bound >= best_total - tol or bset.tobytes() in evaluated:
            break  # the bound meets the best plan, or within the gap of a subproblem already solved
        _, q_dual, res = sub(bset)
        iterations += 1
        cuts.append(lshaped_cut(q_dual, lower, bset))
        cuts.append(lp_cut(inst, bset))
        if res.objective < best_total:
            best_total, best = res.objective, res
    gap = max(0.0, (best_total - bound) / max(abs(best_total), 1e-9)) if np.isfinite(bound) else None
    return PlanResult.from_plan(
        "benders",
        status if best.status != Status.TIME_LIMIT else Status.TIME_LIMIT,
        inst,
        best.sorties,
        gap=gap,
        dual_bound=bound if np.isfinite(bound) else None,
        runtime_s=time.perf_counter() - t0,
        reason=f"{iterations} integer subproblems, {lp_rounds} relaxation rounds over {int(safe.sum())} safe bases",
    )
