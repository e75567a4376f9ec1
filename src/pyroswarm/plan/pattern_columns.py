"""The integer program over a slot's drone patterns (`pyroswarm.plan.patterns`' columns), in SCIP:
y binary, pattern counts integer, the predictor's epigraph, started from a known plan; the solution's
patterns dealt to the drones of their class (`_deal`); and `_Background`, which runs it in a thread
beside the branch and price.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.local import whole_cells

if TYPE_CHECKING:
    from pyroswarm.plan.pattern_classes import _Class


def _deal(
    inst: SlotInstance, cls: list[_Class], used: list[tuple[int, tuple[int, ...], int]], on: set[int] | None = None
) -> list[tuple[int, int]]:
    """(drone, cell) pairs from patterns with counts ((class, cells, count)): each pattern dealt to
    that many of its class's drones, cells outside `on` (when given) left out, then `whole_cells`:
    surplus drops removed (each cell keeps its ceil(g) nearest drones: fewer sorties only loosen C1
    and C6), and a cell with too few drops dropped."""
    free = {k: list(c.drones) for k, c in enumerate(cls)}
    pairs = []
    for k, pat, n in used:
        for _ in range(n):
            l = free[k].pop(0)
            pairs += [(l, i) for i in pat if on is None or i in on]
    return whole_cells(inst, pairs)


class _Background:
    """fn(*args, **kw) in a thread of its own: SCIP solves without holding the GIL, so its integer
    program runs on a second core beside the branch and price. fn takes holder (a dict it puts its
    SCIP model in), so that `stop` can interrupt the solve; join returns fn's result."""

    def __init__(self, fn, *args, **kw):
        import threading

        self.holder: dict = {}
        self.result, self.error = None, None
        self.thread = threading.Thread(
            target=self._run, args=(fn, args, dict(kw, holder=self.holder)), daemon=True, name="pyroswarm-columns"
        )
        self.thread.start()

    def _run(self, fn, args, kw) -> None:
        try:
            self.result = fn(*args, **kw)
        except BaseException as exc:  # re-raised in the caller's thread by join
            self.error = exc

    def done(self) -> bool:
        return not self.thread.is_alive()

    def stop(self) -> None:
        from pyroswarm.plan.scip import interrupt_solve

        m = self.holder.get("model")
        if m is None or self.done():
            return  # (not built yet: its own time limit ends it)
        self.holder["stopped"] = True
        interrupt_solve(m, lambda: not self.done())

    def join(self):
        self.thread.join()
        if self.error is not None:
            raise self.error
        return self.result


def solve_columns(
    inst: SlotInstance,
    cls: list[_Class],
    cols: list[tuple[int, tuple[int, ...]]],
    start: list[tuple[int, int]],
    *,
    time_limit: float,
    seed: int = 0,
    fixed_bases: np.ndarray | None = None,
    fixed_y: np.ndarray | None = None,
    stop_at: float | None = None,
    holder: dict | None = None,
) -> list[tuple[int, int]]:
    """The master as an integer program over the columns cols ((class index, sorted cells) pairs):
    y binary, pattern counts integer, in SCIP, started from `start`'s patterns (which must be among
    the columns). The solution's patterns are dealt to the class's drones and surplus drops removed
    (each cell keeps its ceil(g) nearest drones). Returns (drone, cell) pairs. stop_at: stop once a
    plan's slot objective is at most this."""
    from pyroswarm.plan.scip import _scip, optimize

    cand = sorted({i for _, pat in cols for i in pat})
    class_of = {l: k for k, c in enumerate(cls) for l in c.drones}
    by: dict[int, list[int]] = {}
    for l, i in start:
        by.setdefault(int(l), []).append(int(i))

    scip = _scip()
    w = inst.weights
    const, coef, ep = inst.burn_model(cand, fixed_y)  # (with y fixed, a leaf's, the predictor is a constant)
    offset = w.burn * const  # what SCIP's objective leaves out
    need = inst.drops_needed
    m = scip.Model("patterns")
    m.hideOutput()
    if holder is not None:  # for `_Background.stop`
        holder["model"] = m
    m.setParam("limits/time", float(time_limit))
    m.setParam("limits/gap", 1e-4)
    # as for the per-drone model: 5 root cut rounds and no presolve probing (on a 96-cell, 50-drone
    # slot's columns: 48,486 after 1 s and 47,878 after 3 s, against 51,129 and 49,207 at SCIP's defaults)
    m.setParam("separating/maxroundsroot", 5)
    m.setParam("propagating/probing/maxprerounds", 0)
    m.setParam("randomization/randomseedshift", int(seed) % 2**31)
    if stop_at is not None:  # a plan this good is proven by a bound already known: stop there
        m.setParam("limits/primal", float(stop_at - offset) - 1e-9 * abs(float(stop_at)))
    y = {int(i): m.addVar(f"y{i}", vtype="B") for i in cand}
    if fixed_y is not None:  # y as given (a node of the branching in `pattern_plan`)
        for i, v in y.items():
            m.fixVar(v, float(fixed_y[i]))
    b = {}
    for j in range(inst.n_bases):
        lo = hi = float(bool(fixed_bases[j])) if fixed_bases is not None else None
        b[j] = m.addVar(
            f"b{j}",
            vtype="B",
            lb=lo if lo is not None else 0.0,
            ub=0.0 if not inst.base_safe[j] else (hi if hi is not None else 1.0),
        )
    lam = [m.addVar(f"p{p}", vtype="I", lb=0.0, ub=float(len(cls[k].drones))) for p, (k, _) in enumerate(cols)]
    cover: dict[int, list] = {i: [] for i in y}
    for p, (_, pat) in enumerate(cols):
        for i in pat:
            cover[i].append(lam[p])
    for i, vs in cover.items():
        m.addCons(scip.quicksum(vs) >= int(need[i]) * y[i])
    for k, c in enumerate(cls):
        m.addCons(scip.quicksum(lam[p] for p, (kk, _) in enumerate(cols) if kk == k) <= len(c.drones) * b[c.j])
    z = []
    burn = 0.0
    if ep is not None and ep.n_z:
        z = [m.addVar(f"z{q}", lb=0.0) for q in range(ep.n_z)]
        terms: list[list] = [[] for _ in range(ep.n_z)]
        for r_, c_, v_ in zip(ep.a_rows, ep.a_cols, ep.a_vals, strict=True):
            terms[r_].append(float(v_) * z[c_])
        for r_, c_, v_ in zip(ep.b_rows, ep.b_cols, ep.b_vals, strict=True):
            if int(c_) in y:
                terms[r_].append(float(v_) * y[int(c_)])
        for q in range(ep.n_z):
            m.addCons(z[q] >= scip.quicksum(terms[q]) + float(ep.c[q]))
        burn = w.burn * scip.quicksum(float(ep.obj[q]) * z[q] for q in np.flatnonzero(ep.obj))
    burn = burn + w.burn * scip.quicksum(float(coef[i]) * v for i, v in y.items() if coef[i] != 0.0)
    move = scip.quicksum(
        float(2.0 * w.move * inst.dist_m[list(pat), cls[k].j].sum()) * lam[p] for p, (k, pat) in enumerate(cols)
    )
    m.setObjective(burn + w.base * scip.quicksum(b.values()) + move, "minimize")
    # the start as a complete solution
    index = {col: p for p, col in enumerate(cols)}
    count = np.zeros(len(cols))
    for l, cs in by.items():
        p = index.get((class_of.get(l, -1), tuple(sorted(cs))))
        if p is None:
            raise ValueError(f"solve_columns: drone {l}'s start pattern is not a column")
        count[p] += 1
    yv = np.zeros(inst.n_cells)
    drops = np.bincount([int(i) for _, i in start], minlength=inst.n_cells)
    yv[drops >= need] = 1.0
    sol = m.createSol()
    for p, v in enumerate(lam):
        m.setSolVal(sol, v, float(count[p]))
    for i, v in y.items():
        m.setSolVal(sol, v, float(yv[i]))
    used = {int(inst.drone_base[l]) for l, _ in start}
    for j, v in b.items():
        on = bool(fixed_bases[j]) if fixed_bases is not None else j in used
        m.setSolVal(sol, v, 1.0 if on else 0.0)
    if z:
        for zq, val in zip(z, ep.forward(yv), strict=True):
            m.setSolVal(sol, zq, float(val))
    m.addSol(sol)
    try:
        optimize(m)
    except KeyboardInterrupt:
        if holder is None or not holder.get("stopped"):
            raise  # a real Ctrl-C; a `_Background.stop` only ends the solve, with its best plan
    if m.getNSols() == 0:
        return list(start)
    best = m.getBestSol()
    on = {i for i, v in y.items() if m.getSolVal(best, v) > 0.5}
    return _deal(inst, cls, [(k, pat, int(round(m.getSolVal(best, lam[p])))) for p, (k, pat) in enumerate(cols)], on)
