"""Drone patterns: column generation over each drone's feasible cell sets, and a plan from the
columns found ("price and branch"). `mip-ccro` and `benders` start from it, and its bound can end a
solve before SCIP runs.

Why: with whole-cell quenching a slot is an assignment of cells, each needing ceil(g_i) distinct
drones, to drones of limited time. In the per-drone model's LP a fractional x packs a drone's time
better than any set of whole sorties can, so its bound is weak, and both SCIP's heuristics and the
local search miss good packings. Written by patterns, a drone flies one feasible set of cells (a
column): the LP over patterns is the strong, bin-packing-like one, and the integer program over the
columns it generates gives plans the per-drone model does not find in its time limit (measured in
docs/plan.md).

Drones that are interchangeable this slot (same base, battery, working time and reachable cells)
form a class and share their columns. The master, over y (cells put out), the predictor's z, the
bases b and the pattern counts lambda:

    min  omega_1 (C(y) + c'y) + omega_2 sum_j b_j + sum_p cost_p lambda_p
    s.t. sum_{p contains i} lambda_p >= ceil(g_i) y_i         (each cell put out gets its drops)
         sum_{p in class k} lambda_p <= n_k b_j(k)            (drones of a class, base open)
         the predictor's epigraph in (y, z)

(>= rows: surplus drops are dropped afterwards, which only loosens C1 and C6). Pricing, one problem
per class, finds the most profitable feasible pattern at the LP's duals. A class's feasible patterns
are few enough to enumerate (a subset of a feasible pattern is feasible, so level by level in
numpy), and pricing over them is one sparse product: exact. Past ENUMERATE_CAP patterns a class is
priced by greedy constructions while they find columns, then by a search over the patterns of the
cells that pay, pruned by a knapsack bound (exact, `_Class.search`); past `pattern_classes.SEARCH_CAP` its profit is
bounded by a knapsack's LP bound. Every way the Lagrangian bound LP_master + sum_k n_k min(0,
rho_k - max profit_k) is a valid lower bound on the slot's optimum at every round where every class
was priced in full. No library prices this: a pattern's feasibility is the robust slot time of
`pyroswarm.plan.local.fits`. The master LP is HiGHS (highspy), one model warm-started
across rounds and nodes; the integer programs over the columns are SCIP. Then a branch and price on
the counts of cells that need the same drops and on y (`pattern_plan`) closes the gap the LP leaves.
"""

from __future__ import annotations

import heapq
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.local import fits, whole_cells
from pyroswarm.plan.pattern_classes import _Class
from pyroswarm.plan.pattern_columns import _Background, _deal, solve_columns
from pyroswarm.plan.result import order_sorties, score

ENUMERATE_CAP = 1_500_000  # feasible patterns per class enumerated for exact pricing, at most
TOTAL_CAP = 3_000_000  # and over all classes of a slot
# Of pattern_plan's time, at most, for SCIP over the root's columns; it stops sooner once its plan is
# within the gap of the root's bound. For a tight gap (below LOOSE_GAP) the branch and price has to
# run anyway and its leaves find plans too: 0.3 took seed 7 of docs/plan.md's goal row (0.1 %) from
# 4.4 to 5.9 s and no seed got a better plan. For a loose one the root's bound often proves a good
# plan at once: on the bundled 300-cell fire's first slot (1 %), 0.1 left five of six SCIP seeds at
# the 30 s limit at 1.4 %, 0.3 proved 0.96 % in 5-6 s with each.
ROOT_IP, ROOT_IP_LOOSE, LOOSE_GAP = 0.1, 0.3, 0.005
# SCIP over the root's columns runs in a thread beside the branch and price when the root's column
# generation converged and the gap is tight (`pattern_plan`), after this long (s) waiting for it
BACKGROUND_WAIT = 0.3
DIVE = 0.2  # of pattern_plan's time, at most, for a dive and price at a leaf (`_Master.dive`)
# A branch and price still open after this share of pattern_plan's time dives from the root for a plan
# (`pattern_plan`'s y-dive), in at most DIVE of the time
Y_DIVE_AT = 0.25


def _highs(highspy):
    """A quiet HiGHS model. highspy prints its banner on stdout when the process's first model is
    made, before any option can be set; stdout carries results (`plan --json`), so that first
    construction runs with file descriptor 1 pointed at /dev/null."""
    global _HIGHS_QUIET
    if not _HIGHS_QUIET:
        sys.stdout.flush()
        saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        try:
            h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            os.close(null)
        _HIGHS_QUIET = True
    else:
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


_HIGHS_QUIET = False


def rel_gap(primal: float, dual: float) -> float:
    """SCIP's relative gap: |primal - dual| / min(|primal|, |dual|); 0 if equal, inf if of other signs."""
    if primal == dual:
        return 0.0
    if primal * dual < 0 or min(abs(primal), abs(dual)) < 1e-12 or not np.isfinite(dual):
        return float("inf")
    return abs(primal - dual) / min(abs(primal), abs(dual))


def drone_classes(inst: SlotInstance, usable: np.ndarray) -> list[list[int]]:
    """Drones grouped by (base, battery, working time, cells they may bomb): interchangeable this slot."""
    groups: dict[tuple, list[int]] = {}
    for l in np.flatnonzero(usable.any(axis=0)):
        key = (int(inst.drone_base[l]), float(inst.battery[l]), float(inst.time_left[l]), usable[:, l].tobytes())
        groups.setdefault(key, []).append(int(l))
    return list(groups.values())


class _Master:
    """The pattern master's LP over a growing pool of columns, with bounds on y and on the group
    counts (the branching of `pattern_plan`). Each cell row has a slack at a large cost, so the LP is
    feasible whatever y is forced to; the true problem has slack 0, so the LP's value stays a lower
    bound.

    A group is the candidate cells that need the same number of drops (two or more of them); its row
    counts the cells of the group put out, sum_{i in group} y_i, between bounds the branching sets
    (free at the root). The row holds y only, so it changes no column's price."""

    def __init__(self, inst: SlotInstance, cls: list[_Class], cand: np.ndarray, fixed_bases, penalty: float):
        self.inst, self.cls, self.cand = inst, cls, cand
        w = inst.weights
        need = inst.drops_needed
        self.row_of = np.full(inst.n_cells, -1)
        self.row_of[cand] = np.arange(len(cand))
        # the predictor reduced to the units that may switch when only the candidate cells are quenched
        const, coef, ep = inst.burn_model(cand)
        self.nz = nz = ep.n_z if ep is not None else 0
        self.ny, self.nb, self.nk = ny, nb, nk = len(cand), inst.n_bases, len(cls)
        self.offset = w.burn * const
        rows, cols, vals = [], [], []
        rows += list(range(ny))  # cell rows: g_i y_i - s_i - sum lambda <= 0
        cols += list(range(ny))
        vals += [float(need[i]) for i in cand]
        if nz:
            rows += list(ny + np.asarray(ep.a_rows)) + list(ny + np.arange(nz))
            cols += list(ny + np.asarray(ep.a_cols)) + list(ny + np.arange(nz))
            vals += list(np.asarray(ep.a_vals, dtype=np.float64)) + [-1.0] * nz
            bc = np.asarray(ep.b_cols)
            keep = self.row_of[bc] >= 0
            rows += list(ny + np.asarray(ep.b_rows)[keep])
            cols += list(self.row_of[bc[keep]])
            vals += list(np.asarray(ep.b_vals, dtype=np.float64)[keep])
        for k, c in enumerate(cls):
            rows.append(ny + nz + k)
            cols.append(ny + nz + c.j)
            vals.append(-float(len(c.drones)))
        # Base rows, added as cuts where the LP breaks them (`_separate`): a base's drones drop on cell i
        # at most ceil(g_i) times, and only if it is open: sum over its columns holding i of lambda <=
        # ceil(g_i) b_j. Valid for the plans without surplus drops, among which an optimal plan is (a
        # surplus drop removed leaves a cheaper pattern). Without them the LP opened a base by the
        # share of its drones it flew: a slot whose one base flew 4 of 36 drones paid 1/9 of the base's
        # cost in the bound, and its 0.1 % gap went to SCIP's per-drone model, slot after slot. All of
        # them from the start made the goal row's hard slots slower (300 more rows for cuts rarely cut).
        self.base_row: dict[tuple[int, int], int] = {}
        rows += list(range(ny))  # the slacks
        cols += list(ny + nz + nb + np.arange(ny))
        vals += [-1.0] * ny
        self.n0 = ny + nz + nb + ny
        self.n_rows = ny + nz + nk
        self.rhs = np.concatenate(
            [np.zeros(ny), -np.asarray(ep.c, dtype=np.float64) if nz else np.zeros(0), np.zeros(nk)]
        )
        self.c_fixed = np.concatenate(
            [
                w.burn * coef[cand],
                w.burn * np.asarray(ep.obj, dtype=np.float64) if nz else [],
                w.base * np.ones(nb),
                penalty * np.ones(ny),
            ]
        )
        base_lo = np.zeros(nb) if fixed_bases is None else np.asarray(fixed_bases, dtype=np.float64)
        base_hi = np.where(inst.base_safe, 1.0 if fixed_bases is None else base_lo, 0.0)
        self.bounds_rest = (
            [(0.0, None)] * nz
            + [(min(lo, hi), hi) for lo, hi in zip(base_lo, base_hi, strict=True)]
            + [(0.0, None)] * ny
        )
        self.cols: list[tuple[int, tuple[int, ...]]] = []
        self.seen: set[tuple[int, tuple[int, ...]]] = set()
        self.rounds = 0
        # One HiGHS model for the whole search: columns are added and y's bounds changed in place, so
        # every LP starts from the last basis (scipy's linprog solves each from scratch).
        import highspy

        self._highspy = highspy
        self.h = h = _highs(highspy)
        inf = highspy.kHighsInf
        ar = sparse.csr_matrix((vals, (rows, cols)), shape=(self.n_rows, self.n0))
        lower = np.zeros(self.n0)
        upper = np.concatenate([np.ones(ny), [inf if hi is None else hi for _, hi in self.bounds_rest]])
        lower[ny:] = [lo for lo, _ in self.bounds_rest]
        h.addVars(self.n0, lower, upper)
        h.changeColsCost(self.n0, np.arange(self.n0, dtype=np.int32), self.c_fixed)
        h.addRows(
            self.n_rows,
            np.full(self.n_rows, -inf),
            self.rhs,
            ar.nnz,
            ar.indptr[:-1].astype(np.int32),
            ar.indices.astype(np.int32),
            ar.data,
        )
        self.inf = inf
        self.kOptimal = highspy.HighsModelStatus.kOptimal
        self.groups = need_groups(need[cand])
        for g in self.groups:
            h.addRow(-inf, inf, len(g), g.astype(np.int32), np.ones(len(g)))
        self.group_rows = np.arange(self.n_rows, self.n_rows + len(self.groups), dtype=np.int32)
        self.n_rows += len(self.groups)

    def free_groups(self) -> tuple[np.ndarray, np.ndarray]:
        """Group-count bounds that bound nothing (the root's)."""
        return np.full(len(self.groups), -self.inf), np.full(len(self.groups), self.inf)

    def add(self, k: int, pat: tuple[int, ...]) -> bool:
        if (k, pat) in self.seen or not pat:
            return False
        self.seen.add((k, pat))
        self.cols.append((k, pat))
        j = self.cls[k].j
        cost = float(2.0 * self.inst.weights.move * self.inst.dist_m[list(pat), j].sum())
        cuts = [self.base_row[i, j] for i in pat if (i, j) in self.base_row]
        idx = np.array([int(self.row_of[i]) for i in pat] + [self.ny + self.nz + k] + cuts, dtype=np.int32)
        self.h.addCol(cost, 0.0, self.inf, len(idx), idx, np.array([-1.0] * len(pat) + [1.0] * (1 + len(cuts))))
        return True

    def _separate(self, x: np.ndarray, room: float) -> int:
        """Add the base rows (see __init__) that the LP solution x breaks; returns how many. None where
        opening every half-open base fully would raise the LP by less than `room`: there the cuts
        cannot matter to the gap, and their rows only slow the LPs."""
        b = x[self.ny + self.nz : self.ny + self.nz + self.nb]
        half = (b > 1e-6) & (b < 1.0 - 1e-6)
        if self.inst.weights.base * float((1.0 - b[half]).sum()) < room:
            return 0
        flown: dict[tuple[int, int], float] = {}
        for (k, pat), v in zip(self.cols, x[self.n0 :], strict=False):
            if v > 1e-9:
                for i in pat:
                    flown[i, self.cls[k].j] = flown.get((i, self.cls[k].j), 0.0) + float(v)
        need = self.inst.drops_needed
        new = [
            (i, j) for (i, j), v in sorted(flown.items()) if (i, j) not in self.base_row and v > need[i] * b[j] + 1e-6
        ]
        for i, j in new:
            cols = [self.n0 + c for c, (k, pat) in enumerate(self.cols) if self.cls[k].j == j and i in pat]
            idx = np.array([self.ny + self.nz + j] + cols, dtype=np.int32)
            self.h.addRow(-self.inf, 0.0, len(idx), idx, np.array([-float(need[i])] + [1.0] * len(cols)))
            self.base_row[i, j] = self.n_rows + len(self.base_row)
        return len(new)

    def generate(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        deadline: float,
        max_rounds: int = 500,
        stop: tuple[float, float] | None = None,
        basis=None,
        full: bool = False,
        groups: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> dict:
        """Column generation with y in [lo, hi] (over candidate cells) and the group counts in groups
        (lower, upper; None: free): until no column prices out
        (exact classes), the round limit, the deadline, or (stop = (objective, gap)) a bound that
        proves that objective within the gap. basis: an earlier LP basis to start from (a parent
        node's; the columns added since start at their lower bound), else the last LP's. full: no
        partial pricing (`_Class.price`). Returns lp,
        bound (the best Lagrangian bound of the rounds, valid for this y box), last (the last round's),
        rc (y's reduced costs there), y [n_cells], lam, converged, basis (the last LP's)."""
        h = self.h
        h.changeColsBounds(
            self.ny,
            np.arange(self.ny, dtype=np.int32),
            np.asarray(lo, dtype=np.float64),
            np.asarray(hi, dtype=np.float64),
        )
        if self.groups:
            gl, gu = self.free_groups() if groups is None else groups
            h.changeRowsBounds(
                len(self.groups), self.group_rows, np.asarray(gl, dtype=np.float64), np.asarray(gu, dtype=np.float64)
            )
        if basis is not None:
            cols, rows = basis
            start = self._highspy.HighsBasis()
            start.col_status = cols + [self._highspy.HighsBasisStatus.kLower] * (self.n0 + len(self.cols) - len(cols))
            # base rows added since start basic (their slacks)
            added = self.n_rows + len(self.base_row) - len(rows)
            start.row_status = rows + [self._highspy.HighsBasisStatus.kBasic] * added
            start.valid = True
            h.setBasis(start)
        out = self._rounds(deadline, max_rounds, stop, full)
        if out["y"] is not None:
            b = h.getBasis()
            out["basis"] = (list(b.col_status), list(b.row_status))
        return out

    def _rounds(self, deadline: float, max_rounds: int, stop: tuple[float, float] | None, full: bool) -> dict:
        out = {"lp": np.inf, "bound": -np.inf, "y": None, "lam": None, "converged": False, "basis": None}
        h = self.h
        for _ in range(max_rounds):
            h.run()
            self.rounds += 1
            if h.getModelStatus() != self.kOptimal:
                return out
            sol = h.getSolution()
            x = np.asarray(sol.col_value)
            lp = float(h.getInfo().objective_function_value) + self.offset
            marg = -np.asarray(sol.row_dual)
            pi = np.zeros(self.inst.n_cells)
            pi[self.cand] = np.maximum(marg[: self.ny], 0.0)
            rho = np.maximum(marg[self.ny + self.nz : self.ny + self.nz + self.nk], 0.0)
            # a base row's dual (<= 0) prices cell i for the patterns of that base's classes
            at_base = None
            if self.base_row:
                at_base = np.zeros((self.inst.n_cells, self.nb))
                for (i, j), r in self.base_row.items():
                    at_base[i, j] = min(0.0, float(sol.row_dual[r]))
            added, lagrange = 0, lp
            for k, cl in enumerate(self.cls):
                duals = pi if at_base is None else pi + at_base[:, cl.j]
                pats, best = cl.price(duals, float(rho[k]), full=full)
                new = sum(self.add(k, pat) for pat in pats)
                if best is None and not new:  # (its best patterns are columns already: in full, then)
                    pats, best = cl.price(duals, float(rho[k]), full=True)
                    new = sum(self.add(k, pat) for pat in pats)
                added += new
                # Lagrangian bound: at any duals, LP* >= LP_RMP + sum_k n_k min(0, min reduced cost in k);
                # none this round where a class was priced in part only (best None)
                lagrange += -np.inf if best is None else len(cl.drones) * min(0.0, rho[k] - best)
            y = np.zeros(self.inst.n_cells)
            y[self.cand] = x[: self.ny]
            lagrange -= 1e-7 * max(1.0, abs(lagrange))
            out.update(
                lp=lp,
                y=y,
                lam=x[self.n0 :],
                bound=max(out["bound"], lagrange),
                last=lagrange,
                rc=np.asarray(sol.col_dual)[: self.ny],
                slack=float(x[self.n0 - self.ny : self.n0].sum()),
            )
            if stop is not None and rel_gap(stop[0], out["bound"]) <= stop[1]:
                return out  # the bound already proves the plan stop[0] within the gap stop[1]
            if not added:
                if self._separate(x, 0.5 * (stop[1] if stop is not None else 0.0) * abs(lp)):
                    continue  # the LP again, with the cuts: the bound of this round stays valid
                out["converged"] = True
                return out
            if time.perf_counter() > deadline:
                return out
        return out

    def dive(self, y: np.ndarray, deadline: float) -> list[tuple[int, tuple[int, ...], int]] | None:
        """Dive and price at a leaf: with y fixed at y (0/1 over all cells), column generation to
        convergence, then the column of the largest fractional lambda held at its ceiling (a lower
        bound on it), or, where the LP then needs a slack, at its floor (an upper bound), and again,
        until every lambda is whole. Returns the columns used, as (class, cells, count), or None when
        the LP needs a slack either way, turns infeasible or the time runs out. The columns' bounds
        are restored before it returns.

        Why: at some leaves of the branch and price y is whole but lambda is not, and neither SCIP over
        the columns found so far nor the per-drone model finds a plan for that y. They are tight bin
        packings (on the goal row's seed 21 of docs/plan.md, one class's six drones carry exactly 7
        cells each, 4 of 6 four-drop cells and 3 of 18 one-drop ones). Fixing the LP's largest
        pattern and pricing again finds such packings (Vance et al.'s dive for cutting stock), where
        a greedy or a depth-first search over the class's patterns did not. The floor where the
        ceiling fails: on seed 34 of the 60-seed goal row the ceiling's LP needed a slack at the
        optimal y, the leaf stayed open (0.006 % below the optimum, against the 0.1 % asked) and the
        slot went to the 30 s limit; with the floor the dive finds the optimum at once."""
        yc = np.round(y[self.cand])
        fixed: list[int] = []
        try:
            out = self.generate(yc, yc, deadline, full=True)
            while out["y"] is not None and out["converged"] and out["slack"] <= 1e-6:
                lam = out["lam"]
                frac = np.flatnonzero(np.abs(lam - np.round(lam)) > 1e-6)
                if not len(frac):
                    return [(k, pat, int(round(v))) for (k, pat), v in zip(self.cols, lam, strict=True) if v > 0.5]
                if time.perf_counter() > deadline:
                    return None
                p = int(frac[np.argmax(lam[frac])])
                self.h.changeColBounds(self.n0 + p, float(np.ceil(lam[p])), self.inf)
                fixed.append(p)
                last = out
                out = self.generate(yc, yc, deadline, full=True)
                if out["y"] is not None and out["converged"] and out["slack"] > 1e-6:
                    # the ceiling leaves no packing: the column held at its floor instead (once each)
                    self.h.changeColBounds(self.n0 + p, 0.0, float(np.floor(last["lam"][p])))
                    out = self.generate(yc, yc, deadline, full=True)
            return None
        finally:
            for p in fixed:
                self.h.changeColBounds(self.n0 + p, 0.0, self.inf)


def need_groups(need: np.ndarray) -> list[np.ndarray]:
    """The groups of `_Master`'s count rows: the positions of the cells that need the same number of
    drops (need), for each number needed by two or more."""
    return [g for g in (np.flatnonzero(need == v) for v in np.unique(need)) if len(g) >= 2]


def _fractional(v: np.ndarray) -> np.ndarray:
    """Where v (y in [0, 1]) is neither 0 nor 1."""
    return (v > 1e-6) & (v < 1 - 1e-6)


def _branch(
    yc: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    grp: tuple[np.ndarray, np.ndarray],
    groups: list[np.ndarray],
    need: np.ndarray,
) -> list[tuple[np.ndarray, np.ndarray, tuple]]:
    """A branch-and-price node's two children, as (lo, hi, group bounds) (the caller explores the one of
    lower bound first): on the count of a group (`_Master`) whose count is fractional at the node's y (yc, over the
    candidate cells; need: their drops), the most fractional weighted by its drops, count >= ceil
    then count <= floor; else on the most fractional y, weighted the same way, 1 then 0. Every whole
    y of the node lies in exactly one child.

    Why the counts first: cells that need the same drops are near substitutes, and the LP spreads a
    fractional count over many of them (seed 40 of docs/plan.md's 60-seed goal row: 11 four-drop
    cells at 0.5-0.8 at the root). Branching on one cell at a time the LP moves the fraction to
    another, and the bound creeps (seeds 24 and 47: 0.4 % and 0.3 % short after 30 s and 1,500 and
    1,000 nodes); on the count, each child moves it by a whole cell."""
    if groups:
        counts = np.array([yc[g].sum() for g in groups])
        off = np.abs(counts - np.round(counts)) * np.array([need[g[0]] for g in groups], dtype=np.float64)
        k = int(np.argmax(off))
        if off[k] > 1e-6:
            (gl, gu), out = grp, []
            for up in (True, False):
                gl2, gu2 = gl.copy(), gu.copy()
                if up:  # (with the node's own bounds, never tighter at its LP's y, so for any y)
                    gl2[k] = max(gl[k], np.ceil(counts[k]))
                else:
                    gu2[k] = min(gu[k], np.floor(counts[k]))
                out.append((lo, hi, (gl2, gu2)))
            return out
    frac = np.flatnonzero(_fractional(yc))
    q = int(frac[np.argmax(np.minimum(yc[frac], 1 - yc[frac]) * need[frac])])
    out = []
    for v in (1.0, 0.0):
        lo2, hi2 = lo.copy(), hi.copy()
        lo2[q] = hi2[q] = v
        out.append((lo2, hi2, grp))
    return out


@dataclass
class PatternPlan:
    """What `pattern_plan` found: the plan as (drone, cell) pairs, a lower bound on the slot's optimum,
    whether it proves the plan within the gap asked for, and the work done (LPs solved, branch-and-price
    nodes, cells fixed by reduced cost, leaf dives that gave a plan, y-dives that reached a leaf,
    columns, the root LP's value, seconds)."""

    pairs: list[tuple[int, int]] = field(default_factory=list)
    bound: float = -np.inf
    proven: bool = False
    rounds: int = 0
    nodes: int = 0
    fixed: int = 0
    dives: int = 0
    y_dives: int = 0
    columns: int = 0
    lp: float = float("nan")
    seconds: float = 0.0


def pattern_plan(
    inst: SlotInstance,
    start: list[tuple[int, int]],
    *,
    time_limit: float = 5.0,
    max_rounds: int = 200,
    seed: int = 0,
    fixed_bases: np.ndarray | None = None,
    gap: float = 1e-3,
) -> PatternPlan:
    """A whole-cell plan (list of (drone, cell) pairs) from drone patterns, never worse than the plan
    `start`, and a lower bound on the slot's optimum (`PatternPlan`). fixed_bases (bool [J]): bases
    open or shut as given (Benders' subproblem).

    Column generation at the root; SCIP over the root's columns for a plan (in a thread: after
    BACKGROUND_WAIT seconds the branch and price starts beside it, and takes its plan when it is
    done); then branch and price:
    branching on the most fractional count of a group of cells that need the same drops, else on the
    most fractional y (both weighted by their drops), best first with plunging (the better child
    next), columns generated at every node from its parent's LP basis, y fixed by reduced cost, until
    the bound proves the best plan within the gap or the time runs out; past Y_DIVE_AT of the time, one
    dive over y from the root for a plan. A node whose y comes out integral gets its plan from SCIP
    over the columns with y fixed; if that plan is not within the gap of the node's bound, a dive and
    price at that y (`_Master.dive`) may find one; if neither is, the node's bound stays in the final
    bound (no branching on patterns)."""
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    usable = inst.usable()
    if fixed_bases is not None:
        usable = usable & np.asarray(fixed_bases, dtype=bool)[inst.drone_base][None, :]
    need = inst.drops_needed.astype(np.int64)
    usable = inst.coverable(usable)
    classes = drone_classes(inst, usable)
    info = PatternPlan()
    if not classes:
        info.pairs = list(start)
        return info
    cand = np.flatnonzero(usable.any(axis=1))
    cls = [_Class(inst, ls, np.flatnonzero(usable[:, ls[0]])) for ls in classes]
    room = TOTAL_CAP  # patterns enumerated over all classes, at most (memory: about 100 bytes each)
    for c in sorted(cls, key=lambda c: len(c.cells)):
        if room > 0 and c.enumerate(min(ENUMERATE_CAP, room)):
            room -= c.inc.shape[0]
    class_of = {l: k for k, ls in enumerate(classes) for l in ls}
    # the start's whole cells by the usable drones (what a valid start is; anything else is dropped)
    start = whole_cells(inst, [(int(l), int(i)) for l, i in start if usable[i, l]])
    best_pairs = list(start)
    best = score(inst, order_sorties(inst, start)).objective
    master = _Master(inst, cls, cand, fixed_bases, penalty=10.0 * (abs(best) + 1.0))
    by: dict[int, list[int]] = {}
    for l, i in start:
        by.setdefault(l, []).append(i)
    for l, cs in by.items():
        if l in class_of:
            master.add(class_of[l], tuple(sorted(cs)))
    for k, c in enumerate(cls):  # singletons of every cell one sortie can reach: columns everywhere
        for i in c.cells[np.argsort(c.d, kind="stable")]:
            if fits(inst, c.drones[0], [int(i)]):
                master.add(k, (int(i),))

    def done(bound: float) -> PatternPlan:
        info.pairs, info.bound, info.proven = best_pairs, float(bound), bool(rel_gap(best, bound) <= gap)
        info.rounds, info.columns, info.seconds = master.rounds, len(master.cols), time.perf_counter() - t0
        return info

    lo, hi = np.zeros(len(cand)), np.ones(len(cand))
    # For a loose gap the plan is most often the integer program's over the root's columns (below), so
    # they are priced in full: with partial pricing there too, the bundled 300-cell fire (1 %, 3 seeds)
    # found other plans within the gap, and seed 1 flew 75,150 cells instead of 59,390
    root = master.generate(lo, hi, t0 + 0.4 * time_limit, max_rounds, stop=(best, gap), full=gap >= LOOSE_GAP)
    info.lp = root["lp"]
    if root["y"] is None or rel_gap(best, root["bound"]) <= gap:
        return done(root["bound"])
    background = None  # SCIP over the root's columns, beside the branch and price
    if root["lp"] < best - gap * abs(best):
        share = ROOT_IP_LOOSE if gap >= LOOSE_GAP else ROOT_IP
        args = (inst, cls, list(master.cols), start)
        kw = dict(
            seed=seed,
            fixed_bases=fixed_bases,
            time_limit=max(0.05, min(share * time_limit, deadline - time.perf_counter())),
            stop_at=root["bound"] * (1.0 + gap) if root["bound"] > 0 else None,
        )
        if root["converged"] and gap < LOOSE_GAP:
            # Not for a loose gap: there the branch and price often proves the gap first with a worse
            # plan, and stopping SCIP then gave the bundled 300-cell fire (1 %) 20 % more flying
            # (71,586 cells against 59,554) and a 3.6 % higher mission cost
            background = _Background(solve_columns, *args, **kw)
        else:
            pairs = solve_columns(*args, **kw)
            obj = score(inst, order_sorties(inst, pairs)).objective
            if obj < best:
                best, best_pairs = obj, pairs
    if not root["converged"]:
        return done(root["bound"])

    def merge(wait: bool) -> None:
        """The background program's plan, once it is done (or waited for), if it is better."""
        nonlocal background, best, best_pairs
        if background is None or not (wait or background.done()):
            return
        pairs, background = background.join(), None
        obj = score(inst, order_sorties(inst, pairs)).objective
        if obj < best:
            best, best_pairs = obj, pairs

    if background is not None:
        # An easy slot's program ends at once, at a plan the root's bound proves: wait that long
        background.thread.join(timeout=min(BACKGROUND_WAIT, kw["time_limit"]))
        merge(wait=False)
        if rel_gap(best, root["bound"]) <= gap:  # (only its plan can have closed the gap: it is done)
            return done(root["bound"])
    box = (lo, hi)  # the root's

    def search() -> list[float]:
        """The branch and price below the root: the bounds of what stays open, kept or pruned."""
        kept: list[float] = []  # bounds of leaves with integral y that stay open
        pruned = np.inf  # the least bound of the nodes pruned (within the gap of the plan, or above it)

        def integral(y: np.ndarray) -> bool:
            return not _fractional(y[cand]).any()

        def leaf(b: float, y: np.ndarray, keep: bool = True) -> None:
            """A node whose y is integral: its plan from SCIP over the columns with y fixed. keep: the
            node is one of the tree's, so its bound stays in the final one if its plan is not within
            the gap (not for the y-dive's leaf, whose bound is its own branch's only)."""
            nonlocal best, best_pairs
            pairs = solve_columns(
                inst,
                cls,
                master.cols,
                [],
                seed=seed,
                fixed_bases=fixed_bases,
                fixed_y=np.round(y),
                time_limit=max(0.05, min(0.1 * time_limit, deadline - time.perf_counter())),
            )
            obj = score(inst, order_sorties(inst, pairs)).objective
            if rel_gap(obj, b) > gap:  # (a dive at most DIVE of the time, as SCIP's program above has 0.1)
                used = master.dive(y, min(deadline, time.perf_counter() + DIVE * time_limit))
                if used is not None:
                    dived = _deal(inst, cls, used)
                    obj2 = score(inst, order_sorties(inst, dived)).objective
                    info.dives += 1
                    if obj2 < obj:
                        obj, pairs = obj2, dived
            if obj < best:
                best, best_pairs = obj, pairs
            if keep and rel_gap(obj, b) > gap:
                kept.append(b)

        def branch(y: np.ndarray, lo: np.ndarray, hi: np.ndarray, grp: tuple[np.ndarray, np.ndarray]) -> list:
            return _branch(y[cand], lo, hi, grp, master.groups, need[cand])

        def y_dive(node: dict, lo: np.ndarray, hi: np.ndarray) -> None:
            """A plan from a dive over y: every y the LP has at 0 or 1 held there, the fractional one
            nearest 0 or 1 rounded, columns priced again, until y is whole (a leaf, `leaf`); a rounding
            to 1 whose LP needs a slack goes to 0 instead. It ends without a plan where the LP reaches
            the best plan's objective (nothing better below).

            Why: where the branch and price stays open its plan is often the start's or SCIP's over
            the root's columns, and the tree, one cell at a time, reaches few leaves. On seed 19 of
            docs/plan.md's goal row (classes too big to price exactly, the bound weak) the plan after
            30 s was 2.6 % above the root's LP; one dive step gave a plan 0.16 % above it."""
            lo, hi = lo.copy(), hi.copy()
            end = min(deadline, time.perf_counter() + DIVE * time_limit)
            while time.perf_counter() < end:
                yc = node["y"][cand]
                free = hi > lo
                frac = np.flatnonzero(free & _fractional(yc))
                if not len(frac):
                    info.y_dives += 1
                    leaf(node["bound"], node["y"], keep=False)
                    return
                hi[free & (yc <= 1e-6)] = 0.0
                lo[free & (yc >= 1 - 1e-6)] = 1.0
                q = int(frac[np.argmax(np.abs(yc[frac] - 0.5))])
                lo[q] = hi[q] = np.round(yc[q])
                last, node = node, master.generate(lo, hi, end, max_rounds, basis=node["basis"])
                if node["y"] is not None and node["converged"] and node["slack"] > 1e-6 and lo[q] == 1.0:
                    lo[q] = hi[q] = 0.0
                    node = master.generate(lo, hi, end, max_rounds, basis=last["basis"])
                if (
                    node["y"] is None
                    or not node["converged"]
                    or node["slack"] > 1e-6
                    or rel_gap(best, node["lp"]) <= gap
                    or node["lp"] >= best
                ):
                    return

        def closed(b: float) -> bool:
            return rel_gap(best, b) <= gap or b >= best

        def fix(node: dict, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Reduced-cost fixing: a cell whose y sits at a bound with reduced cost d, at the duals of the
            node's last Lagrangian bound L, has every plan of the node with y flipped at L + |d| or more
            (the Lagrangian is linear in y at fixed duals). Where that closes the gap, y stays at its bound
            below this node; L + |d| joins the pruned bounds."""
            nonlocal pruned
            yc, rc, last = node["y"][cand], node["rc"], node["last"]
            up = (yc <= lo + 1e-9) & (hi > lo) & (rc > 0) & np.array([closed(last + r) for r in rc])
            dn = (yc >= hi - 1e-9) & (hi > lo) & (rc < 0) & np.array([closed(last - r) for r in rc])
            if not (up.any() or dn.any()):
                return lo, hi
            pruned = min([pruned] + [last + abs(r) for r in rc[up | dn]])
            info.fixed += int(up.sum() + dn.sum())
            lo, hi = lo.copy(), hi.copy()
            hi[up] = lo[up]
            lo[dn] = hi[dn]
            return lo, hi

        if integral(root["y"]):
            leaf(root["bound"], root["y"])
            return kept
        lo0, hi0 = fix(root, *box)
        heap = [(root["bound"], 0, lo0, hi0, master.free_groups(), root["y"], root["basis"])]
        count = 1
        # Plunging: after a branching the better child is branched next, outside the heap, down to a leaf
        # or a node the plan closes; then best first again. All other nodes wait in the heap as before,
        # so the bound is unchanged; what changes is that leaves, and plans, come early (seed 12 of
        # docs/plan.md's goal row found its optimum at its last node; plunging: 306 -> 168 nodes).
        plunge = None
        dived = False
        while (heap or plunge is not None) and time.perf_counter() < deadline:
            merge(wait=False)
            if not dived and time.perf_counter() > t0 + Y_DIVE_AT * time_limit:
                dived = True
                y_dive(root, lo0, hi0)
            if plunge is not None:
                item, plunge = plunge, None
                if closed(item[0]):
                    pruned = min(pruned, item[0])
                    continue
            else:
                item = heapq.heappop(heap)
                if rel_gap(best, item[0]) <= gap:
                    heap.append(item)
                    break
            bound, _, lo, hi, grp, y, basis = item
            children = []
            for lo2, hi2, grp2 in branch(y, lo, hi, grp):
                node = master.generate(lo2, hi2, deadline, max_rounds, stop=(best, gap), basis=basis, groups=grp2)
                info.nodes += 1
                if node["y"] is None:  # the LP failed: the child keeps its parent's bound
                    kept.append(bound)
                    continue
                b2 = max(bound, node["bound"])  # the Lagrangian bound is valid at any round
                if rel_gap(best, b2) <= gap or b2 >= best:
                    pruned = min(pruned, b2)
                    continue
                if integral(node["y"]):
                    leaf(b2, node["y"])
                    continue
                lo2, hi2 = fix(node, lo2, hi2)
                children.append((b2, count, lo2, hi2, grp2, node["y"], node["basis"]))
                count += 1
            if children:
                children.sort(key=lambda c: c[:2])
                plunge = children.pop(0)
            for c in children:
                heapq.heappush(heap, c)
        rest = [h[0] for h in heap] + ([plunge[0]] if plunge is not None else [])
        return rest + kept + [pruned]

    try:
        rest = search()
    except BaseException:  # (Ctrl-C included) the thread's solve stops too
        if background is not None:
            background.stop()
        raise
    bound = min(rest + [best])
    if background is not None and rel_gap(best, bound) <= gap:
        # proven, by the heap's best node or with every node closed: the thread's plan so far is all
        # that is wanted (when only the first stopped it, seed 1 of docs/plan.md's goal row waited
        # out the thread's 2.5 s after the heap had emptied)
        background.stop()
    merge(wait=True)
    return done(bound)
