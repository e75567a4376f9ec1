"""The slot model (T1)-(C8) in SCIP through PySCIPOpt. The only module that imports pyscipopt.

Formulation (exact, no big-M):
- b_j in {0, 1} for safe bases (C8: unsafe bases get no variable); x_il in {0, 1} for each drone l and
  cell i it may bomb (available, home base safe, reachable: C2); x_il <= b_j(l).
- C4, all-or-nothing (whole-cell quenching): y_i in {0, 1} and sum_l x_il = ceil(g_i) y_i; a cell
  that fewer than ceil(g_i) drones may bomb gets no variables. C1: sum_i 2 D_ij x_il <= D_l u_l.
- The last sortie: m_il <= x_il, sum_i m_il <= 1, theta_l = sum_i D_ij m_il. The drone may fly any one
  sortie last and skip its return; the solver picks the one that helps, the farthest. (This replaces
  the paper's theta/M construction by an equivalent one without a big-M.)
- C6 (`chance=True`, Proposition 1): sum_i (2 D_ij / alpha + mu_i) x_il - theta_l / alpha
  + kappa ||R_l' x_l|| <= Delta, R_l R_l' = Sigma restricted to drone l's cells; written as
  sum w^2 <= t^2 with t >= 0 declared, the form SCIP recognizes as a second-order cone
  (`sqrt(sum w^2) <= t` was treated as general nonlinear: measured, docs/plan.md).
- `sortie_cap` (plain MIP): sum_i x_il <= cap instead of C6, plus the slot at nominal times.
- The predictor: q_i = y_i enters the LP epigraph z >= A z + B q + c, z >= 0.
Objective (T1): omega_1 (const + obj'z + the linear terms k + c'y of `SlotInstance.linear_burn`: the
value of the future and of cells put out) + omega_2 sum_j b_j + 2 omega_3 sum D_ij x_il.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pyroswarm.errors import InputError, SolverError
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.patterns import pattern_plan, rel_gap
from pyroswarm.plan.result import PlanResult, Status, order_sorties, score

_IPOPT_OPTIONS = Path(__file__).with_name("ipopt.opt")
KNAPSACK_ROWS = True
DIVE_SHARE = 0.25  # of the time limit, at most, for the dive after the root
PATTERN_SHARE = 0.5  # of the time limit, at most, for the drone-pattern start before SCIP
Y_PRIORITY = 10  # y is branched on before x


_INTERRUPT: tuple | None = None  # (wake-up pipe's write end, lock, {"model": the solve running}) once made


def interrupt_solve(model, running) -> None:
    """model.interruptSolve(), from another thread. SCIP refuses it between the stages of a solve
    (its set-up, its end) with an exception; then again a moment later, until it takes or running()
    (is that solve still going?) turns False."""
    for _ in range(1000):
        try:
            model.interruptSolve()
            return
        except Exception:
            if not running():
                return
            time.sleep(0.001)


def _interrupt_watcher() -> tuple:
    """One daemon thread for the process, blocked on a pipe that Python's signal wake-up writes to;
    on SIGINT, SIGTERM or SIGHUP it asks the running SCIP solve to stop. (A thread per solve, joined after it, hung:
    a join now and then never returned.)"""
    global _INTERRUPT
    if _INTERRUPT is None:
        import os
        import signal
        import threading

        r, w = os.pipe()
        os.set_blocking(w, False)
        lock, running = threading.Lock(), {"model": None}

        # SIGTERM and SIGHUP are the command's interrupt too (the CLI turns them into KeyboardInterrupt)
        stops = {int(getattr(signal, n)) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)}

        def watch() -> None:
            while True:
                if stops.intersection(os.read(r, 64)):
                    with lock:
                        m = running["model"]
                    if m is not None:
                        interrupt_solve(m, lambda m=m: running["model"] is m)

        threading.Thread(target=watch, daemon=True, name="pyroswarm-scip-interrupt").start()
        _INTERRUPT = (w, lock, running)
    return _INTERRUPT


def optimize(model) -> None:
    """model.optimize(), with Ctrl-C that stops the whole command, at once.

    SCIP catches SIGINT itself and only ends the solve, and when the solve ends for another reason
    first (a node limit) it loses the signal: the run went on as if nothing had happened. Here SCIP
    does not catch it (misc/catchctrlc off): Python's own handler records it, and a watcher thread
    woken by Python's signal wake-up file descriptor asks SCIP to stop (`interruptSolve`; the solve
    runs without the GIL). When the solve returns, Python raises KeyboardInterrupt as usual."""
    import signal
    import threading

    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        # Not ours to manage (a worker thread, or the caller handles SIGINT), but not SCIP's either: its
        # handler is the process's while it solves, so from a thread it took Ctrl-C from the main thread
        # and printed "pressed CTRL-C" on stdout, where results go. The signal is the caller's (for the
        # pattern phase's thread: the main thread's KeyboardInterrupt, which stops the thread's solve).
        model.setParam("misc/catchctrlc", False)
        model.optimizeNogil()
        if model.getStatus() == "userinterrupt":
            raise KeyboardInterrupt
        return
    w, lock, running = _interrupt_watcher()
    model.setParam("misc/catchctrlc", False)
    with lock:
        running["model"] = model
    old = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    try:
        model.optimizeNogil()
    finally:
        signal.set_wakeup_fd(old)
        with lock:
            running["model"] = None
    if model.getStatus() == "userinterrupt":
        raise KeyboardInterrupt


def _scip():
    try:
        import pyscipopt
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise SolverError("the MIP planners need PySCIPOpt: pip install pyscipopt") from exc
    return pyscipopt


# Past this a coefficient is beyond what SCIP solves reliably (it takes 1e20 as infinite, and its
# tolerances are 1e-6 to 1e-9 of the values it compares)
COEF_MAX = 1e12


def check_coefficients(inst: SlotInstance) -> None:
    """A one-line InputError naming the scenario key when the slot's numbers would make a coefficient
    of the model non-finite or past COEF_MAX (SCIP's "error in input data"): the chance factor
    sqrt((1 - risk) / risk), flight minutes (distance / speed), the delivery moments."""
    with np.errstate(all="ignore"):
        d = float(inst.dist_m.max()) if inst.dist_m.size else 0.0
        terms = (
            ("safety.risk", "the chance constraint's factor sqrt((1 - risk) / risk)", inst.kappa),
            ("fleet.speed_m_per_min", "flight minutes per metre, 1 / speed", 1.0 / inst.speed_m_per_min),
            (
                "fleet.speed_m_per_min",
                "the longest flight's minutes, 2 x distance / speed",
                2.0 * d / inst.speed_m_per_min,
            ),
            ("delivery.mean_minutes", "the mean delivery minutes", float(np.max(inst.mu, initial=0.0))),
            ("delivery.cv", "the delivery-time variance (min^2)", float(np.max(np.abs(inst.sigma), initial=0.0))),
        )
    for key, what, v in terms:
        if not (np.isfinite(v) and abs(v) <= COEF_MAX):
            raise InputError(
                f"{key}: {what} is {v:.3g}, past the {COEF_MAX:.0e} the solver takes; give {key} a "
                f"value nearer its default"
            )


@contextmanager
def scip_errors(what: str):
    """Turn PySCIPOpt's bare `Exception("SCIP: ...")` (an input SCIP refuses, an LP it cannot solve)
    into one SolverError naming `what` was being solved; other exceptions pass."""
    try:
        yield
    except SolverError:
        raise
    except Exception as exc:
        if not str(exc).startswith("SCIP"):
            raise
        raise SolverError(
            f"{what}: {exc} (SCIP could not solve the model; numbers far from the scenario "
            f"defaults, e.g. objective weights, can cause this)"
        ) from None


def solve_slot(
    inst: SlotInstance,
    name: str,
    *,
    chance: bool = True,
    sortie_cap: int | None = None,
    time_limit: float = 30.0,
    gap: float = 1e-3,
    seed: int = 0,
    fixed_bases: np.ndarray | None = None,
    verbose: bool = False,
    params: dict | None = None,
    start: list | None = None,
    dive: bool = True,
    patterns: bool = True,
) -> PlanResult:
    """Solve one slot. fixed_bases (bool [J]) fixes b (used by Benders' subproblem); verbose shows
    SCIP's log on stdout; start (a list of Sortie, e.g. greedy's plan) is handed to SCIP as a complete
    solution, its first incumbent; patterns (robust model with a start): first improve the start by
    `pyroswarm.plan.patterns.pattern_plan`; dive: if the root does not close the gap, `_y_dive` on
    the root LP's y and hand SCIP what it finds. Numbers SCIP would refuse are a one-line InputError
    naming the key (`check_coefficients`); SCIP's own errors a one-line SolverError (`scip_errors`)."""
    check_coefficients(inst)
    with scip_errors(f"planner {name}: the slot of {inst.n_cells} burning cells"):
        return _solve_slot(
            inst,
            name,
            chance=chance,
            sortie_cap=sortie_cap,
            time_limit=time_limit,
            gap=gap,
            seed=seed,
            fixed_bases=fixed_bases,
            verbose=verbose,
            params=params,
            start=start,
            dive=dive,
            patterns=patterns,
        )


def build_model(inst: SlotInstance, *, chance: bool = True, sortie_cap: int | None = None, name: str = "slot"):
    """The slot's MIP as a PySCIPOpt model, not solved: MIP+CCRO's (chance=True, the robust chance
    constraint as a second-order cone) or the plain MIP's (chance=False with its uniform sortie_cap).
    Its objective, the constant included (SCIP's objective offset), is the planners' objective: solve
    it with `model.optimize()`, or write it for another solver with `model.writeProblem("slot.cip")`
    (or .lp / .mps, where the cone fits the format)."""
    check_coefficients(inst)
    scip = _scip()
    m = scip.Model(name)
    m.hideOutput()
    with scip_errors(f"build_model: the slot of {inst.n_cells} burning cells"):
        _build(scip, m, inst, chance=chance, sortie_cap=sortie_cap, fixed_bases=None)
    return m


def _solve_slot(
    inst: SlotInstance,
    name: str,
    *,
    chance: bool,
    sortie_cap: int | None,
    time_limit: float,
    gap: float,
    seed: int,
    fixed_bases: np.ndarray | None,
    verbose: bool,
    params: dict | None,
    start: list | None,
    dive: bool,
    patterns: bool,
) -> PlanResult:
    t0 = time.perf_counter()
    bound, patterned = -np.inf, False
    if start and chance and patterns and inst.coverable().any():  # (cells _build gives a y)
        patterned = True
        # A better start from drone patterns, and their Lagrangian bound: if it proves the start within
        # the gap, SCIP is not needed (nor its model, made only after: 2.4 ms to create one, 30 ms to
        # build it, of a slot of 0.03-0.1 s); otherwise the bound enters it as a row on the objective.
        found = pattern_plan(
            inst,
            [(s.drone, s.cell) for s in start],
            seed=seed,
            fixed_bases=fixed_bases,
            time_limit=PATTERN_SHARE * time_limit,
            gap=gap,
        )
        start = order_sorties(inst, found.pairs)
        bound = found.bound
        if found.proven:
            return _result(name, inst, start, Status.OPTIMAL, bound, time.perf_counter() - t0)
    scip = _scip()
    m = scip.Model(name)
    if not verbose:
        m.hideOutput()
    _set_params(m, time_limit, gap, seed, params)
    x, b, _, aux = _build(scip, m, inst, chance=chance, sortie_cap=sortie_cap, fixed_bases=fixed_bases)
    if np.isfinite(bound):
        m.addCons(aux["objective"] >= bound - aux["offset"])
    if patterned:
        m.setParam("limits/time", max(0.01, time_limit - (time.perf_counter() - t0)))
    if start:
        _warm_start(m, inst, x, b, aux, [(s.drone, s.cell) for s in start], fixed_bases)
    if dive and aux["y"]:
        # Stop after the root, dive on its LP's y, hand SCIP the plan found, then go on.
        m.setParam("limits/nodes", 1)
        optimize(m)
        if m.getStatus() == "nodelimit" and m.getGap() > gap:
            plan = _y_dive(
                scip,
                inst,
                aux,
                chance=chance,
                sortie_cap=sortie_cap,
                fixed_bases=fixed_bases,
                time_limit=min(DIVE_SHARE * time_limit, time_limit - (time.perf_counter() - t0)),
                gap=gap,
                params=params,
            )
            if plan:
                sol = m.createOrigSol()  # the problem is transformed by now
                _fill(m, sol, inst, x, b, aux, plan, fixed_bases)
                m.addSol(sol)
        m.setParam("limits/nodes", -1)
        # SCIP's clock does not count the dive: give it what is left of the wall-clock limit
        m.setParam("limits/time", max(0.01, m.getSolvingTime() + time_limit - (time.perf_counter() - t0)))
    optimize(m)
    status = m.getStatus()
    runtime = time.perf_counter() - t0
    if m.getNSols() == 0:
        if status == "infeasible":
            return PlanResult(name, Status.INFEASIBLE, runtime_s=runtime, reason="the slot model is infeasible")
        raise SolverError(f"SCIP found no plan for the slot (status {status}, {runtime:.1f} s)")
    sol = m.getBestSol()
    pairs = [(l, i) for (i, l), v in x.items() if m.getSolVal(sol, v) > 0.5]
    sorties = order_sorties(inst, pairs)
    st = {"optimal": Status.OPTIMAL, "gaplimit": Status.OPTIMAL, "timelimit": Status.TIME_LIMIT}.get(
        status, Status.FEASIBLE
    )
    dual = max(float(m.getDualbound()), bound)
    if st == Status.TIME_LIMIT and rel_gap(score(inst, sorties).objective, dual) <= gap:
        st = Status.OPTIMAL  # the patterns' bound closes what SCIP's did not
    return _result(name, inst, sorties, st, dual, runtime)


def _result(name: str, inst: SlotInstance, sorties: list, status: Status, dual: float, runtime: float) -> PlanResult:
    g = rel_gap(score(inst, sorties).objective, dual)
    return PlanResult.from_plan(
        name,
        status,
        inst,
        sorties,
        gap=g if np.isfinite(g) else None,
        dual_bound=dual if np.isfinite(dual) else None,
        runtime_s=runtime,
    )


def _set_params(m, time_limit: float, gap: float, seed: int, params: dict | None) -> None:
    m.setParam("limits/time", max(0.01, float(time_limit)))
    m.setParam("limits/gap", float(gap))
    m.setParam("randomization/randomseedshift", int(seed) % 2**31)
    # The root's cut loop closes the last few percent of gap slowly on this model (measured: 3.6-5.1 s
    # at default, 0.6-1.5 s with 5 rounds, on Sub40x40 fires of 6-32 cells and 20 drones); branching
    # does the rest faster.
    m.setParam("separating/maxroundsroot", 5)
    # Presolve dominated the rest (0.3-1.1 s of 0.6-1.7 s on ~100-cell slots, all solved at the root),
    # most of it probing that found nothing; without presolve probing the median 100-cell solve fell
    # from 1.29 s to 0.68 s (6 seeds, benchmarks/bench_plan.py's fires). SCIP's symmetry handling
    # (orbitopes over identical drones of one base) stays on: without it one of those slots took 5.5 s.
    m.setParam("propagating/probing/maxprerounds", 0)
    # SCIP 10's NLP heuristics (Ipopt + MUMPS) crashed the process ("free(): invalid pointer") on one of
    # the 20 benchmark slots of 100 cells; PySCIPOpt issue #1234 traces such crashes to MUMPS' METIS
    # ordering, and with MUMPS' AMD ordering (mumps_pivot_order 0) the same slot solved.
    m.setParam("nlpi/ipopt/optfile", str(_IPOPT_OPTIONS))
    for k, v in (params or {}).items():
        m.setParam(k, v)


def _y_dive(
    scip,
    inst: SlotInstance,
    aux: dict,
    *,
    chance: bool,
    sortie_cap: int | None,
    fixed_bases: np.ndarray | None,
    time_limit: float,
    gap: float,
    params: dict | None,
):
    """A plan from the root LP of the slot model: the same model with y fixed where the LP's y is 0
    or 1 (fractional ones left free), solved for x. Returns (drone, cell) pairs, or None.

    Why: whole-cell quenching makes the slot an assignment of cells, each needing ceil(g) distinct
    drones, to drones of limited time, and SCIP's primal heuristics and the local search both miss
    packings the LP finds. On a 52-cell, 50-drone slot of a 100x100 fire the local search's plan was
    28,453 and the root LP's bound 27,053; fixing y at the LP's (all 0 or 1) gave a plan of 27,054 in
    8 s, where SCIP alone was at 5 % gap after 30 s (one-off, docs/plan.md)."""
    if time_limit <= 0.05:
        return None
    try:
        yv = {i: v.getLPSol() for i, v in aux["y"].items()}
    except Exception:  # noqa: BLE001 - no LP at the root (solved in presolve): nothing to dive on
        return None
    sub = scip.Model("dive")
    sub.hideOutput()
    _set_params(sub, time_limit, gap, 0, params)
    x, b, _, sub_aux = _build(scip, sub, inst, chance=chance, sortie_cap=sortie_cap, fixed_bases=fixed_bases)
    for i, v in sub_aux["y"].items():
        if yv[i] > 1 - 1e-6:
            sub.fixVar(v, 1.0)
        elif yv[i] < 1e-6:
            sub.fixVar(v, 0.0)
    optimize(sub)
    if sub.getNSols() == 0:
        return None
    sol = sub.getBestSol()
    return [(l, i) for (i, l), v in x.items() if sub.getSolVal(sol, v) > 0.5]


def _warm_start(
    m, inst: SlotInstance, x: dict, b: dict, aux: dict, plan: list[tuple[int, int]], fixed_bases: np.ndarray | None
) -> bool:
    """Hand SCIP a plan (a list of (drone, cell) pairs) as a complete solution, its first incumbent.
    A partial solution over x and b alone is not enough: SCIP 10 ignores one whose share of unset
    variables exceeds 85 % ("unknown rate is too large"), which it is here, with the cone and predictor
    variables outnumbering x. Returns whether SCIP accepted it."""
    used = {int(inst.drone_base[l]) for l, _ in plan}
    if fixed_bases is not None and any(not fixed_bases[j] for j in used):
        return False
    sol = m.createSol()
    _fill(m, sol, inst, x, b, aux, plan, fixed_bases)
    return bool(m.addSol(sol))


def _fill(
    m,
    sol,
    inst: SlotInstance,
    x: dict,
    b: dict,
    aux: dict,
    plan: list[tuple[int, int]],
    fixed_bases: np.ndarray | None = None,
) -> None:
    """Set every variable of `_build`'s model in sol to the values a plan implies: x and b (b as fixed,
    if it is), m on each drone's farthest cell, t = slack / kappa and w = R'x, and z by the predictor's
    forward pass."""
    used = {int(inst.drone_base[l]) for l, _ in plan}
    chosen = {(int(i), int(l)) for l, i in plan}
    for key, v in x.items():
        m.setSolVal(sol, v, 1.0 if key in chosen else 0.0)
    for j, v in b.items():
        on = bool(fixed_bases[j]) if fixed_bases is not None else j in used
        m.setSolVal(sol, v, 1.0 if on else 0.0)
    drops = np.zeros(inst.n_cells)
    for _, i in plan:
        drops[i] += 1
    yv = (drops >= inst.drops_needed).astype(np.float64)
    for i, v in aux["y"].items():
        m.setSolVal(sol, v, float(yv[i]))
    for l, d in aux["drone"].items():
        xs = np.array([1.0 if (i, l) in chosen else 0.0 for i in d["cells"]])
        dist = inst.dist_m[d["cells"], int(inst.drone_base[l])]
        far = int(np.argmax(np.where(xs > 0, dist, -1.0))) if xs.any() else -1
        for k, mv in enumerate(d["last"]):
            m.setSolVal(sol, mv, 1.0 if k == far else 0.0)
        if "t" in d:
            theta = dist[far] if far >= 0 else 0.0
            nominal = float(((2.0 * dist / inst.speed_m_per_min + inst.mu[d["cells"]]) * xs).sum())
            slack = float(inst.time_left[l]) - nominal + theta / inst.speed_m_per_min
            m.setSolVal(sol, d["t"], max(0.0, slack / inst.kappa))
            for wk, val in zip(d["w"], d["r"].T @ xs, strict=True):
                m.setSolVal(sol, wk, float(val))
    if aux["z"]:
        for zk, val in zip(aux["z"], aux["ep"].forward(yv), strict=True):
            m.setSolVal(sol, zk, float(val))


def _build(
    scip,
    m,
    inst: SlotInstance,
    *,
    chance: bool,
    sortie_cap: int | None,
    fixed_bases: np.ndarray | None,
    relax: np.ndarray | None = None,
):
    """Add the slot model to m; returns (x, b, base_rows, aux), aux holding the other variables for
    `_fill` (per drone: cells, last = the m, t and w with R; z). With relax = b_bar (float [J]), the
    model is the continuous relaxation at b = b_bar: x and m continuous, no b variables but one row per base
    base_rows[j] = (n_j, row) with right-hand side n_j b_bar_j (n_j times its dual is dQ/db_j), the cone
    replaced by its tangent at x = 1, which under-estimates it everywhere (a norm is convex), and no base
    cost in the objective."""
    vtype = "B" if relax is None else "C"
    base_rows = {}
    time_left = inst.time_left
    w = inst.weights
    alpha = inst.speed_m_per_min
    b = {}
    for j in range(inst.n_bases):
        if inst.base_safe[j]:
            b[j] = m.addVar(f"b{j}", vtype="B")
            if fixed_bases is not None:
                m.fixVar(b[j], float(bool(fixed_bases[j])))
    aux: dict = {"drone": {}, "z": [], "y": {}}
    x: dict[tuple[int, int], object] = {}
    usable = inst.coverable()  # no variables for a cell fewer drones may bomb than it needs
    for i, l in zip(*np.nonzero(usable), strict=True):
        x[int(i), int(l)] = m.addVar(f"x{i}_{l}", vtype=vtype, lb=0.0, ub=1.0)
    by_drone: dict[int, list[int]] = {}
    by_cell: dict[int, list[int]] = {}
    for i, l in x:
        by_drone.setdefault(l, []).append(i)
        by_cell.setdefault(i, []).append(l)
    move = 0
    at_base: dict[int, list] = {}
    for (i, l), v in x.items():
        j = int(inst.drone_base[l])
        if relax is None:
            m.addCons(v <= b[j])
        else:
            at_base.setdefault(j, []).append(v)
        move = move + 2.0 * w.move * inst.dist_m[i, j] * v
    for j, vs in at_base.items():
        # One row per base, sum_x <= n_j b_bar_j: at integer b_bar the same x as x <= b_j (x <= 1). SCIP
        # turns a one-variable row into a bound and reports its dual as 0, so a zero-cost slack keeps
        # every row at two variables or more.
        pad = m.addVar(f"pad{j}", lb=0.0)
        base_rows[j] = (len(vs), m.addCons(scip.quicksum(vs) + pad <= len(vs) * float(relax[j])))
    y = {}
    for i, ls in by_cell.items():
        drops = scip.quicksum(x[i, l] for l in ls)
        if relax is None:
            y[i] = m.addVar(f"y{i}", vtype="B")
            m.addCons(drops == int(inst.drops_needed[i]) * y[i])
            if Y_PRIORITY:
                m.chgVarBranchPriority(y[i], Y_PRIORITY)
        else:
            # the relaxation with y = drops / ceil(g) substituted: an LP in x alone
            y[i] = drops * (1.0 / float(inst.drops_needed[i]))
            m.addCons(drops <= int(inst.drops_needed[i]))
    aux["y"] = y if relax is None else {}
    for l, cells in by_drone.items():
        j = int(inst.drone_base[l])
        d = inst.dist_m[cells, j]
        xs = [x[i, l] for i in cells]
        m.addCons(
            scip.quicksum(2.0 * di * v for di, v in zip(d, xs, strict=True)) <= inst.battery_range_m * inst.battery[l]
        )
        last = [m.addVar(f"m{i}_{l}", vtype=vtype, lb=0.0, ub=1.0) for i in cells]
        aux["drone"][l] = {"cells": cells, "last": last}
        for mv, xv in zip(last, xs, strict=True):
            m.addCons(mv <= xv)
        m.addCons(scip.quicksum(last) <= 1)
        theta = scip.quicksum(di * mv for di, mv in zip(d, last, strict=True))
        nominal = scip.quicksum((2.0 * di / alpha + inst.mu[i]) * v for i, di, v in zip(cells, d, xs, strict=True))
        slack = float(time_left[l]) - nominal + theta / alpha
        sub = inst.sigma[np.ix_(cells, cells)]
        total = float(sub.sum())
        # ||R'x|| >= g'x, the tangent at x = 1; with no spread (delivery.cv = 0) the cone is 0, and so is g
        g = sub.sum(axis=1) / np.sqrt(total) if total > 0 else np.zeros(len(cells))
        if chance and relax is not None:
            m.addCons(slack >= inst.kappa * scip.quicksum(float(gi) * v for gi, v in zip(g, xs, strict=True)))
        elif chance:
            if KNAPSACK_ROWS:
                # An implied all-binary knapsack row: the cone by its tangent at x = 1 (a norm lies above
                # its tangents) and the skipped return by the farthest one. SCIP derives cover cuts from
                # it, which it cannot from the cone.
                a = 2.0 * d / alpha + inst.mu[cells] + inst.kappa * g
                cap = float(time_left[l]) + float(d.max()) / alpha
                m.addCons(scip.quicksum(float(ai) * v for ai, v in zip(a, xs, strict=True)) <= cap)
                # and its cardinality cut: no more sorties than the k cheapest fit
                k = int(np.searchsorted(np.cumsum(np.sort(a)), cap * (1 + 1e-9), side="right"))
                if k < len(xs):
                    m.addCons(scip.quicksum(xs) <= k)
            r = np.linalg.cholesky(sub + 1e-12 * np.eye(len(cells)))
            t = m.addVar(f"t{l}", lb=0.0)
            m.addCons(t * inst.kappa == slack)
            ws = []
            for k in range(len(cells)):
                wk = m.addVar(f"w{l}_{k}", lb=None)
                # w = R' x: column k of R' has entries R[c, k] for c >= k
                m.addCons(wk == scip.quicksum(r[c, k] * xs[c] for c in range(k, len(cells))))
                ws.append(wk)
            m.addCons(scip.quicksum(wk * wk for wk in ws) <= t * t)
            aux["drone"][l].update(t=t, w=ws, r=r)
        else:
            m.addCons(slack >= 0)
            if sortie_cap is not None:
                m.addCons(scip.quicksum(xs) <= sortie_cap)
    burn = 0.0
    # only the predictor's units that may switch when the cells with variables are quenched
    const, coef, ep = inst.burn_model(list(y))
    if ep is not None and ep.n_z:
        z = [m.addVar(f"z{k}", lb=0.0) for k in range(ep.n_z)]
        aux["z"], aux["ep"] = z, ep
        rhs = [float(c) for c in ep.c]
        terms: list[list] = [[] for _ in range(ep.n_z)]
        for r_, c_, v_ in zip(ep.a_rows, ep.a_cols, ep.a_vals, strict=True):
            terms[r_].append(float(v_) * z[c_])
        for r_, c_, v_ in zip(ep.b_rows, ep.b_cols, ep.b_vals, strict=True):
            if int(c_) in y:  # q_i = y_i: whole cells
                terms[r_].append(float(v_) * y[int(c_)])
        for k in range(ep.n_z):
            m.addCons(z[k] >= scip.quicksum(terms[k]) + rhs[k])
        burn = w.burn * scip.quicksum(float(ep.obj[k]) * z[k] for k in np.flatnonzero(ep.obj))
    burn = burn + w.burn * scip.quicksum(float(coef[i]) * v for i, v in y.items() if coef[i] != 0.0)
    # The constant part (cells outside the predictor's reach, the future of every cell) is SCIP's
    # objective offset, so the gap is relative to the whole objective (T1) as the paper states it.
    aux["offset"] = w.burn * const
    base = w.base * scip.quicksum(b.values()) if relax is None else 0.0
    aux["objective"] = burn + base + move
    m.setObjective(aux["objective"], "minimize")
    if relax is None:
        m.addObjoffset(aux["offset"])  # after setObjective, which resets the offset
    return x, b, base_rows, aux


def relaxation_cut(inst: SlotInstance, b_bar: np.ndarray) -> tuple[float, np.ndarray]:
    """A Benders optimality cut from the subproblem's continuous relaxation at b_bar (float [J]):
    returns (v, g) with Q(b) >= Q_LP(b) >= v + g'(b - b_bar) for every b, where Q is the slot's burn and
    move part with bases b and Q_LP its relaxation (x, m continuous, the cone by its tangent at x = 1).
    Q_LP is the value of a linear program whose right-hand side is linear in b, hence convex in b, and
    the duals of the per-base rows sum x <= n_j b_bar_j, times n_j, are a subgradient (LP
    duality). Presolve is off so SCIP's duals
    belong to the rows as written."""
    check_coefficients(inst)
    with scip_errors("planner benders: the relaxation of the slot"):
        return _relaxation_cut(inst, b_bar)


def _relaxation_cut(inst: SlotInstance, b_bar: np.ndarray) -> tuple[float, np.ndarray]:
    scip = _scip()
    m = scip.Model("benders-relaxation")
    m.hideOutput()
    m.setPresolve(scip.SCIP_PARAMSETTING.OFF)
    m.setHeuristics(scip.SCIP_PARAMSETTING.OFF)
    m.disablePropagation()
    _, _, rows, aux = _build(
        scip, m, inst, chance=True, sortie_cap=None, fixed_bases=None, relax=np.asarray(b_bar, dtype=np.float64)
    )
    optimize(m)
    if m.getStatus() != "optimal":
        raise SolverError(f"the Benders relaxation did not solve (status {m.getStatus()})")
    g = np.zeros(inst.n_bases)
    for j, (n_j, row) in rows.items():
        g[j] = n_j * m.getDualsolLinear(row)
    return float(m.getObjVal()) + aux["offset"], g


def solve_master(
    base_cost: float, safe: np.ndarray, lower: float, cuts: list[tuple[float, np.ndarray]], time_limit: float = 30.0
) -> tuple[np.ndarray, float, float]:
    """Benders master: min base_cost sum b + eta, eta >= lower, b_j = 0 for unsafe bases, and for each
    cut (a0, a) the row eta >= a0 + a'b. Returns (b, bound, eta at the solution)."""
    with scip_errors("planner benders: the master problem"):
        return _solve_master(base_cost, safe, lower, cuts, time_limit)


def _solve_master(
    base_cost: float, safe: np.ndarray, lower: float, cuts: list[tuple[float, np.ndarray]], time_limit: float
) -> tuple[np.ndarray, float, float]:
    scip = _scip()
    m = scip.Model("benders-master")
    m.hideOutput()
    m.setParam("limits/time", max(0.01, float(time_limit)))
    b = [m.addVar(f"b{j}", vtype="B", ub=1.0 if safe[j] else 0.0) for j in range(len(safe))]
    eta = m.addVar("eta", lb=float(lower))
    for a0, a in cuts:
        m.addCons(eta >= float(a0) + scip.quicksum(float(a[j]) * b[j] for j in range(len(safe)) if a[j] != 0.0))
    m.setObjective(base_cost * scip.quicksum(b) + eta, "minimize")
    optimize(m)
    if m.getNSols() == 0:
        raise SolverError(f"Benders master found no solution (status {m.getStatus()})")
    sol = m.getBestSol()
    return (np.array([m.getSolVal(sol, v) > 0.5 for v in b]), float(m.getDualbound()), float(m.getSolVal(sol, eta)))
