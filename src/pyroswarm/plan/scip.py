"""The slot model (T1)-(C8) in SCIP through PySCIPOpt. The only module that imports pyscipopt.

Formulation (exact, no big-M):
- b_j in {0, 1} for safe bases (C8: unsafe bases get no variable); x_il in {0, 1} for each drone l and
  cell i it may bomb (available, home base safe, reachable: C2); x_il <= b_j(l).
- C4: sum_l x_il <= ceil(g_i). C1: sum_i 2 D_ij x_il <= D_l u_l.
- The last sortie: m_il <= x_il, sum_i m_il <= 1, theta_l = sum_i D_ij m_il. The drone may fly any one
  sortie last and skip its return; the solver picks the one that helps, the farthest. (This replaces
  the paper's theta/M construction by an equivalent one without a big-M.)
- C6 (`chance=True`, Proposition 1): sum_i (2 D_ij / alpha + mu_i) x_il - theta_l / alpha
  + kappa ||R_l' x_l|| <= Delta, R_l R_l' = Sigma restricted to drone l's cells; written as
  sum w^2 <= t^2 with t >= 0 declared, the form SCIP recognizes as a second-order cone
  (SOLVER-NOTES.md).
- `sortie_cap` (plain MIP): sum_i x_il <= cap instead of C6, plus the slot at nominal times.
- The predictor: q_i = sum_l x_il / ceil(g_i) enters the LP epigraph z >= A z + B q + c, z >= 0.
Objective (T1): omega_1 (const + obj'z) + omega_2 sum_j b_j + 2 omega_3 sum D_ij x_il.
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.errors import SolverError
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Status, order_sorties, score


def _scip():
    try:
        import pyscipopt
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise SolverError("the MIP planners need PySCIPOpt: pip install pyscipopt") from exc
    return pyscipopt


def solve_slot(inst: SlotInstance, name: str, *, chance: bool = True, sortie_cap: int | None = None,
               time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0,
               fixed_bases: np.ndarray | None = None, verbose: bool = False,
               params: dict | None = None) -> PlanResult:
    """Solve one slot. fixed_bases (bool [J]) fixes b (used by Benders' subproblem); verbose shows
    SCIP's log on stdout."""
    t0 = time.perf_counter()
    scip = _scip()
    m = scip.Model(name)
    if not verbose:
        m.hideOutput()
    m.setParam("limits/time", max(0.01, float(time_limit)))
    m.setParam("limits/gap", float(gap))
    m.setParam("randomization/randomseedshift", int(seed) % 2**31)
    # The root's cut loop closes the last few percent of gap slowly on this model (measured: 3.6-5.1 s
    # at default, 0.6-1.5 s with 5 rounds, on Sub40x40 fires of 6-32 cells and 20 drones); branching
    # does the rest faster.
    m.setParam("separating/maxroundsroot", 5)
    for k, v in (params or {}).items():
        m.setParam(k, v)
    usable = inst.usable()
    w = inst.weights
    alpha = inst.speed_m_per_min
    b = {}
    for j in range(inst.n_bases):
        if inst.base_safe[j]:
            b[j] = m.addVar(f"b{j}", vtype="B")
            if fixed_bases is not None:
                m.fixVar(b[j], float(bool(fixed_bases[j])))
    x: dict[tuple[int, int], object] = {}
    for i, l in zip(*np.nonzero(usable), strict=True):
        x[int(i), int(l)] = m.addVar(f"x{i}_{l}", vtype="B")
    by_drone: dict[int, list[int]] = {}
    by_cell: dict[int, list[int]] = {}
    for i, l in x:
        by_drone.setdefault(l, []).append(i)
        by_cell.setdefault(i, []).append(l)
    move = 0
    for (i, l), v in x.items():
        j = int(inst.drone_base[l])
        m.addCons(v <= b[j])
        move = move + 2.0 * w.move * inst.dist_m[i, j] * v
    for i, ls in by_cell.items():
        m.addCons(scip.quicksum(x[i, l] for l in ls) <= int(inst.drops_needed[i]))
    for l, cells in by_drone.items():
        j = int(inst.drone_base[l])
        d = inst.dist_m[cells, j]
        xs = [x[i, l] for i in cells]
        m.addCons(scip.quicksum(2.0 * di * v for di, v in zip(d, xs, strict=True))
                  <= inst.battery_range_m * inst.battery[l])
        last = [m.addVar(f"m{i}_{l}", vtype="B") for i in cells]
        for mv, xv in zip(last, xs, strict=True):
            m.addCons(mv <= xv)
        m.addCons(scip.quicksum(last) <= 1)
        theta = scip.quicksum(di * mv for di, mv in zip(d, last, strict=True))
        nominal = scip.quicksum((2.0 * di / alpha + inst.mu[i]) * v for i, di, v in zip(cells, d, xs, strict=True))
        slack = inst.slot_minutes - nominal + theta / alpha
        if chance:
            r = np.linalg.cholesky(inst.sigma[np.ix_(cells, cells)] + 1e-12 * np.eye(len(cells)))
            t = m.addVar(f"t{l}", lb=0.0)
            m.addCons(t * inst.kappa == slack)
            ws = []
            for k in range(len(cells)):
                wk = m.addVar(f"w{l}_{k}", lb=None)
                # w = R' x: column k of R' has entries R[c, k] for c >= k
                m.addCons(wk == scip.quicksum(r[c, k] * xs[c] for c in range(k, len(cells))))
                ws.append(wk)
            m.addCons(scip.quicksum(wk * wk for wk in ws) <= t * t)
        else:
            m.addCons(slack >= 0)
            if sortie_cap is not None:
                m.addCons(scip.quicksum(xs) <= sortie_cap)
    burn = 0.0
    ep = inst.epigraph
    if ep is not None and ep.n_z:
        z = [m.addVar(f"z{k}", lb=0.0) for k in range(ep.n_z)]
        rhs = [float(c) for c in ep.c]
        terms: list[list] = [[] for _ in range(ep.n_z)]
        for r_, c_, v_ in zip(ep.a_rows, ep.a_cols, ep.a_vals, strict=True):
            terms[r_].append(float(v_) * z[c_])
        # q_i = drops_i / ceil(g_i), built once per cell, not once per epigraph row it enters
        q = {i: scip.quicksum(x[i, l] for l in ls) * (1.0 / float(inst.drops_needed[i])) for i, ls in by_cell.items()}
        for r_, c_, v_ in zip(ep.b_rows, ep.b_cols, ep.b_vals, strict=True):
            if int(c_) in q:
                terms[r_].append(float(v_) * q[int(c_)])
        for k in range(ep.n_z):
            m.addCons(z[k] >= scip.quicksum(terms[k]) + rhs[k])
        burn = w.burn * (ep.const + scip.quicksum(float(ep.obj[k]) * z[k] for k in np.flatnonzero(ep.obj)))
    elif ep is not None:
        burn = w.burn * ep.const
    m.setObjective(burn + w.base * scip.quicksum(b.values()) + move, "minimize")
    m.optimize()
    status = m.getStatus()
    runtime = time.perf_counter() - t0
    if m.getNSols() == 0:
        if status == "infeasible":
            return PlanResult(name, Status.INFEASIBLE, runtime_s=runtime, reason="the slot model is infeasible")
        raise SolverError(f"SCIP found no plan for the slot (status {status}, {runtime:.1f} s)")
    sol = m.getBestSol()
    pairs = [(l, i) for (i, l), v in x.items() if m.getSolVal(sol, v) > 0.5]
    sorties = order_sorties(inst, pairs)
    parts = score(inst, sorties)
    st = {"optimal": Status.OPTIMAL, "gaplimit": Status.OPTIMAL, "timelimit": Status.TIME_LIMIT}.get(status,
                                                                                                 Status.FEASIBLE)
    return PlanResult(name, st, sorties, parts["objective"], parts["burn"], parts["base"], parts["move"],
                      parts["predicted_burn"], gap=float(m.getGap()), dual_bound=float(m.getDualbound()),
                      runtime_s=runtime)


def solve_master(base_cost: float, safe: np.ndarray, lower: float, cuts: list[tuple[float, np.ndarray]],
                 time_limit: float = 30.0) -> tuple[np.ndarray, float]:
    """Benders master: min base_cost sum b + eta, eta >= lower, b_j = 0 for unsafe bases, and for each
    cut (Q_k, S_k) the monotone combinatorial cut eta >= Q_k - (Q_k - lower) sum_{j not in S_k} b_j
    (the slot value can only fall when bases open, so it holds for every b). Returns (b, bound)."""
    scip = _scip()
    m = scip.Model("benders-master")
    m.hideOutput()
    m.setParam("limits/time", max(0.01, float(time_limit)))
    b = [m.addVar(f"b{j}", vtype="B", ub=1.0 if safe[j] else 0.0) for j in range(len(safe))]
    eta = m.addVar("eta", lb=float(lower))
    for q, s in cuts:
        outside = [b[j] for j in range(len(safe)) if not s[j]]
        m.addCons(eta >= q - (q - lower) * scip.quicksum(outside))
    m.setObjective(base_cost * scip.quicksum(b) + eta, "minimize")
    m.optimize()
    if m.getNSols() == 0:
        raise SolverError(f"Benders master found no solution (status {m.getStatus()})")
    sol = m.getBestSol()
    return np.array([m.getSolVal(sol, v) > 0.5 for v in b]), float(m.getObjVal())
