"""`benders`: the slot model solved by Benders decomposition over base activation (Algorithm 1).

Master: which bases open (b). Subproblem: given b, the sortie assignment x with the robust chance
constraint, solved by SCIP's branch-and-cut (`solve_slot` with b fixed); its value Q(b) is the burn
and move part of the objective. Q can only fall when more bases open, so Q(all safe bases) is a
global lower bound L, and after evaluating a base set S_k the combinatorial cut
eta >= Q(S_k) - (Q(S_k) - L) * sum_{j not in S_k} b_j is valid for every b and tight at every subset
of S_k (integer L-shaped method, Laporte and Louveaux 1993, with the monotone strengthening). The loop
stops when the master's bound meets the best plan found, so `benders` reaches the optimum of
`mip-ccro` (within the subproblems' gap). Cuts from the subproblem's continuous relaxation, which
the issue suggests as a strengthening, are not implemented yet.
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Status
from pyroswarm.plan.scip import solve_master, solve_slot


def plan_benders(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    from pyroswarm.plan.planners import _empty

    t0 = time.perf_counter()
    empty = _empty("benders", inst, "", t0)
    if empty is not None:
        return empty
    w_base = inst.weights.base
    safe = inst.base_safe.copy()

    def left():
        return max(0.05, time_limit - (time.perf_counter() - t0))

    evaluated: dict[bytes, PlanResult] = {}

    def sub(bset: np.ndarray) -> tuple[float, PlanResult]:
        key = bset.tobytes()
        if key not in evaluated:
            evaluated[key] = solve_slot(inst, "benders", chance=True, time_limit=left(), gap=gap, seed=seed,
                                        fixed_bases=bset)
        res = evaluated[key]
        return res.burn + res.move, res  # Q(S): the x part; the plan may leave some of S unused

    lower, best = sub(safe)
    best_total = best.objective
    cuts = [(lower, safe.copy())]
    bound = -np.inf
    status = Status.OPTIMAL
    iterations = 1
    while True:
        if time.perf_counter() - t0 > time_limit:
            status = Status.TIME_LIMIT
            break
        bset, bound = solve_master(w_base, safe, lower, cuts, time_limit=left())
        if bound >= best_total - 1e-9 * max(1.0, abs(best_total)):
            break
        q, res = sub(bset)
        iterations += 1
        cuts.append((q, bset.copy()))
        if res.objective < best_total:
            best_total, best = res.objective, res
    out = PlanResult("benders", status if best.status != Status.TIME_LIMIT else Status.TIME_LIMIT, best.sorties,
                     best.objective, best.burn, best.base, best.move, best.predicted_burn,
                     gap=max(0.0, (best_total - bound) / max(abs(best_total), 1e-9)) if np.isfinite(bound) else None,
                     dual_bound=bound if np.isfinite(bound) else None, runtime_s=time.perf_counter() - t0,
                     reason=f"{iterations} subproblems over {int(safe.sum())} safe bases")
    return out
