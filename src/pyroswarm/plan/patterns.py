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
cells that pay, pruned by a knapsack bound (exact, `_Class.search`); past SEARCH_CAP its profit is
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
from pyroswarm.plan.result import order_sorties, score

SEEDS = 6  # greedy pricing constructions started from each of the most profitable cells
ENUMERATE_CAP = 1_500_000  # feasible patterns per class enumerated for exact pricing, at most
TOTAL_CAP = 3_000_000  # and over all classes of a slot
HOT = 20_000  # patterns priced first in a class of more than 4 x HOT (`_Class.price`)
SEARCH_CAP = 500_000  # a bigger class's partial patterns at a level of `_Class.search`, at most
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
COLUMNS = 5  # columns added per class and round (exact pricing)
DIVE = 0.2  # of pattern_plan's time, at most, for a dive and price at a leaf (`_Master.dive`)
# A branch and price still open after this share of pattern_plan's time dives from the root for a plan
# (`pattern_plan`'s y-dive), in at most DIVE of the time
Y_DIVE_AT = 0.25
_TOL = 1e-9


class _Class:
    """Interchangeable drones: their cells, and what one more sortie costs in battery and time."""

    def __init__(self, inst: SlotInstance, drones: list[int], cells: np.ndarray):
        l = drones[0]
        self.drones = drones
        self.j = int(inst.drone_base[l])
        self.cells = cells
        self.d = inst.dist_m[cells, self.j]
        self.nominal = 2.0 * self.d / inst.speed_m_per_min + inst.mu[cells]
        self.sigma = inst.sigma[np.ix_(cells, cells)]
        self.battery = float(inst.battery_range_m * inst.battery[l])
        self.time = float(inst.time_left[l])
        self.move = 2.0 * inst.weights.move * self.d
        self.alpha = inst.speed_m_per_min
        self.kappa = inst.kappa
        self.inc: sparse.csr_matrix | None = None  # every feasible pattern, when enumerated
        self.searchable = True  # else: `search` went past its cap in this slot, greedy pricing only
        self.hot: tuple[np.ndarray, sparse.csr_matrix] | None = None  # (`price`'s partial pricing)
        # the implied knapsack row of `profit_bound`: weights and capacity, fixed for the slot
        total = float(self.sigma.sum())
        # the cone's tangent at all cells; with no spread in delivery (sigma 0) there is no cone term
        g = self.sigma.sum(axis=1) / np.sqrt(total) if total > 0 else np.zeros(len(cells))
        self.knapsack = (self.nominal + self.kappa * g, self.time + float(self.d.max()) / self.alpha)

    def construct(self, profit: np.ndarray, first: int | None, ratio: bool) -> list[int]:
        """A feasible pattern (indices into self.cells) built by adding, while one fits, the cell of
        best profit (ratio: per minute it adds). Only cells of positive profit are added."""
        n = len(self.cells)
        sel = np.zeros(n, dtype=bool)
        s = np.zeros(n)  # Sigma[:, S] summed
        nom = dist = dmax = ss = 0.0
        out: list[int] = []
        base_t = 0.0
        while True:
            new_ss = ss + 2.0 * s + np.diag(self.sigma)
            t = (nom + self.nominal - np.maximum(dmax, self.d) / self.alpha
                 + self.kappa * np.sqrt(np.maximum(new_ss, 0.0)))
            ok = (~sel) & (profit > _TOL) & (t <= self.time - _TOL) & (2.0 * (dist + self.d) <= self.battery - _TOL)
            if not ok.any():
                return out
            if first is not None and not out:
                if not ok[first]:
                    return out
                k = first
            else:
                score = profit / np.maximum(t - base_t, 1e-6) if ratio else profit
                k = int(np.argmax(np.where(ok, score, -np.inf)))
            sel[k] = True
            out.append(k)
            s += self.sigma[:, k]
            ss = float(new_ss[k])
            nom += float(self.nominal[k])
            dist += float(self.d[k])
            dmax = max(dmax, float(self.d[k]))
            base_t = float(t[k])

    def enumerate(self, cap: int) -> bool:
        """Every feasible pattern of the class, as a sparse incidence matrix self.inc [P, n] (`_Walk`);
        False, and no matrix, past cap patterns."""
        walk = _Walk(self, np.arange(len(self.cells)))
        level = walk.first()
        sets, total = [level[1]], len(level[0])
        while len(level[0]):
            grown = walk.children(level, 8 * cap)
            if grown is None:
                return False
            level = grown[1]
            total += len(level[0])
            if total > cap:
                return False
            sets.append(level[1])
        # rows in order, level by level: the CSR arrays directly (no COO sort); columns as self.cells
        indptr = np.concatenate([[0], np.cumsum(np.concatenate([np.full(len(x), x.shape[1]) for x in sets]))])
        indices = walk.order[np.concatenate([x.reshape(-1) for x in sets])].astype(np.int32)
        self.inc = sparse.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(total, len(self.cells)))
        return True

    def price(self, pi: np.ndarray, rho: float, full: bool = False) -> tuple[list[tuple[int, ...]], float | None]:
        """Patterns (sorted cell ids) of negative reduced cost at the duals pi [I] (cell rows) and rho
        (this class's row), best first, and an upper bound on any pattern's profit. Exact over the
        enumerated patterns when there are any (the bound is then the largest profit), else from greedy
        constructions (the bound is `profit_bound`'s) and, once they find none, `search` (exact).
        In a class of more than 4 x HOT patterns the HOT that paid best at the last refresh are
        priced first: if some of them price out, they are the columns and the bound is None (none
        this round); else all of them are priced, and if that finds columns the HOT are chosen
        again. full: all of them at once. (A node's first rounds, which find columns, then price a
        twentieth of the class or less; its last, which shows that nothing prices out, all of it:
        docs/plan.md.)

        Why the search: without it a class past the enumeration cap had only the knapsack bound, so
        its column generation "converged" whenever the constructions found nothing, at a bound below
        the LP (seed 36 of docs/plan.md's goal row, 60-seed run: 1.1 % below the root's LP to the
        end), and the branch and price could not prove what the LP already showed."""
        profit = pi[self.cells] - self.move
        inc = self.inc
        if inc is None:
            # greedy constructions while they find columns (cheap); the exact search when they do not
            pats = self.construct_all(profit, rho)
            if pats:
                return pats, self.profit_bound(profit)
            found = self.search(profit, rho, SEARCH_CAP) if self.searchable else None
            if found is not None:
                return found
            self.searchable = False  # (past the cap once: so again, at about the same duals)
            return [], self.profit_bound(profit)
        if inc.shape[0] == 0:
            return [], 0.0
        if self.hot is not None and not full:  # the patterns that paid best at the last refresh, first
            rows, sub = self.hot
            pats = self._top(sub, sub @ profit, rho, rows)
            if pats:
                return pats, None
        val = inc @ profit
        pats = self._top(inc, val, rho)
        if pats and inc.shape[0] > 4 * HOT:
            rows = np.sort(np.argpartition(-val, HOT - 1)[:HOT])
            self.hot = (rows, inc[rows])
        return pats, max(0.0, float(val.max()))

    def _top(self, inc: sparse.csr_matrix, val: np.ndarray, rho: float, rows: np.ndarray | None = None
             ) -> list[tuple[int, ...]]:
        """The COLUMNS patterns (rows of inc, sorted cell ids) of largest profit val above rho."""
        top = np.flatnonzero(val > rho + 1e-7)  # the columns that price out: few, so this is faster
        if len(top) > COLUMNS:                  # than partitioning all of val
            top = top[np.argpartition(-val[top], COLUMNS - 1)[:COLUMNS]]
        top = top[np.argsort(-val[top], kind="stable")]
        if rows is not None:
            top = rows[top]
            inc = self.inc
        ptr, idx = inc.indptr, inc.indices
        # (greedy constructions' columns as well made the integer programs slower, not better:
        # seeds 2 and 7 of docs/plan.md's goal row took twice as long for the same plans)
        return [tuple(sorted(int(i) for i in self.cells[idx[ptr[p]:ptr[p + 1]]])) for p in top]

    def search(self, profit: np.ndarray, rho: float, cap: int) -> tuple[list[tuple[int, ...]], float] | None:
        """Exact pricing for a class too big to enumerate: the COLUMNS most profitable feasible patterns
        of profit above rho (indices into self.cells) and the largest profit of any pattern, or None
        past cap partial patterns at a level. The enumeration's walk (`_Walk`), over the cells of
        positive profit only (a cell of profit <= 0 taken out leaves a feasible pattern at least as
        profitable), with every partial pattern dropped whose profit plus a bound on what its
        extensions add cannot beat the COLUMNS-th best found (greedy constructions give the first).

        The bound: an extension takes cells farther than the pattern's farthest, each adding at least
        its one-way time, into the room the pattern leaves (`_Walk.room`), so it adds at most the
        fractional knapsack's value of those cells, one-way times as weights, in that room."""
        pos = np.flatnonzero(profit > _TOL)
        if not len(pos):
            return [], 0.0
        walk = _Walk(self, pos)
        order, pr = walk.order, profit[walk.order]
        # For the positions after each k: the cells by profit a one-way minute, their times and profits
        # summed in that order (the fractional knapsack's bound at any room, by a binary search)
        ratio = pr / np.maximum(walk.one_way, 1e-9)
        # all positions' tables in one sorted array, position k's shifted by k * span, so that one
        # binary search serves every partial pattern whatever its farthest cell
        span = float(walk.one_way.sum()) + self.time + 1.0  # more than any room or summed time
        w_all, p_all, r_all = [], [], []
        for k in range(len(order) + 1):
            after = k + np.argsort(-ratio[k:], kind="stable")
            w_all.append(np.concatenate([[0.0], np.cumsum(walk.one_way[after])]) + k * span)
            p_all.append(np.concatenate([[0.0], np.cumsum(pr[after])]))
            r_all.append(np.concatenate([ratio[after], [0.0]]))
        w_all, p_all, r_all = np.concatenate(w_all), np.concatenate(p_all), np.concatenate(r_all)

        def gain(last: np.ndarray, room: np.ndarray) -> np.ndarray:
            """At most what cells after position last add in profit, in time room (a hair more: the
            shifted tables' rounding)."""
            room = np.minimum(np.maximum(room, 0.0), self.time)
            at = (last + 1) * span + room
            q = np.searchsorted(w_all, at, side="right") - 1  # the items taken whole, in that table
            return (p_all[q] + (at - w_all[q]) * r_all[q]) * (1.0 + 1e-9) + 1e-9

        top: dict[tuple[int, ...], float] = {}  # the best patterns found (positions into order)
        where = {int(c): k for k, c in enumerate(order)}
        for first in [None, *(int(k) for k in np.argsort(-profit, kind="stable")[:SEEDS] if profit[k] > _TOL)]:
            pat = self.construct(profit, first, ratio=True)
            if pat:
                top[tuple(sorted(where[k] for k in pat))] = float(profit[pat].sum())

        def floor() -> float:
            vals = sorted(top.values(), reverse=True)
            return max(rho + 1e-7, vals[COLUMNS - 1] if len(vals) >= COLUMNS else -np.inf)

        # The levels kept, as (farthest cell, parent's row in the level before): a pattern's cells are
        # read back from them for the few patterns offered, instead of being carried level by level
        kept: list[tuple[np.ndarray, np.ndarray]] = []

        def offer(last: np.ndarray, par: np.ndarray, val: np.ndarray) -> None:
            good = np.flatnonzero(val > floor())
            if len(good) > COLUMNS:
                good = good[np.argpartition(-val[good], COLUMNS - 1)[:COLUMNS]]
            for r in good:
                cells, p = [int(last[r])], int(par[r])
                for cell, parent in reversed(kept):
                    cells.append(int(cell[p]))
                    p = int(parent[p])
                top[tuple(sorted(cells))] = float(val[r])
            for key in sorted(top, key=top.get, reverse=True)[COLUMNS:]:
                del top[key]

        best = max(top.values(), default=0.0)
        level = walk.first()
        val = pr[level[0]]
        # each kept partial pattern's covariance with every cell, summed over its cells, made from its
        # parent's once the bound has kept it: a child's summed covariance is then one look-up, not a
        # sum over the pattern's cells (`_Walk.children`; seed 36 of docs/plan.md's 60-seed goal row)
        cov, par = np.zeros((1, len(order))), np.zeros(len(level[0]), dtype=np.int64)
        while len(level[0]):
            best = max(best, float(val.max()))
            offer(level[0], par, val)
            grow = val + gain(level[0], walk.room(level)) > floor()
            level, val, par = tuple(None if x is None else x[grow] for x in level), val[grow], par[grow]
            cov = cov[par] + walk.sigma[level[0]]
            kept.append((level[0], par))
            grown = walk.children(level, cap, cov)
            if grown is None:
                return None
            par, level = grown
            val = val[par] + pr[level[0]]
        pats = sorted(((v, k) for k, v in top.items() if v > rho + 1e-7), reverse=True)
        return [tuple(sorted(int(self.cells[order[x]]) for x in k)) for _, k in pats], max(0.0, best)

    def construct_all(self, profit: np.ndarray, rho: float) -> list[tuple[int, ...]]:
        """The best (at most 3) patterns of negative reduced cost from greedy constructions."""
        found: dict[tuple[int, ...], float] = {}
        top = np.argsort(-profit, kind="stable")[:SEEDS]
        for first in [None, *(int(k) for k in top if profit[k] > _TOL)]:
            for ratio in (True, False):
                pat = self.construct(profit, first, ratio)
                if pat:
                    key = tuple(sorted(int(self.cells[k]) for k in pat))
                    found[key] = float(profit[pat].sum()) - rho
        good = sorted((v, k) for k, v in found.items() if v > 1e-7)
        return [k for _, k in reversed(good)][:3]

    def profit_bound(self, profit: np.ndarray) -> float:
        """An upper bound on any feasible pattern's profit: the LP (Dantzig) bound of the knapsack every
        feasible pattern satisfies, the robust time's norm by its tangent at all of the class's cells
        (a norm lies above its tangents) and the skipped return by the farthest one."""
        a, cap = self.knapsack
        pos = np.flatnonzero(profit > 0)
        order = pos[np.argsort(-profit[pos] / a[pos], kind="stable")]
        room, total = cap, 0.0
        for k in order:
            take = min(1.0, room / a[k])
            total += take * profit[k]
            room -= take * a[k]
            if room <= 0:
                break
        return total


class _Walk:
    """The feasible patterns of some of a class's cells, level by level (`_Class.enumerate`,
    `_Class.search`): each pattern of k cells is extended by cells farther from the base than its
    farthest, since a subset of a feasible pattern is feasible. A level is (last, sets, nom, dist,
    ss): per pattern, its farthest cell and its cells (positions into order, nearest first), and its
    nominal time, metres and summed covariance.

    In that order the new cell is the pattern's farthest, the one whose return is skipped, so a
    pattern's time with any cell at position k or beyond is at least its time so far plus the least
    one-way time of those cells: the cells a pattern can take are a range, found by a binary search,
    not tried one by one."""

    def __init__(self, c: _Class, sub: np.ndarray):
        self.c = c
        self.order = o = sub[np.argsort(c.d[sub], kind="stable")]
        self.d, self.nominal = c.d[o], c.nominal[o]
        self.sigma = c.sigma[np.ix_(o, o)]
        self.diag = np.diag(self.sigma)
        self.one_way = self.nominal - self.d / c.alpha  # the time a farthest cell adds
        # the least of positions k.. (non-decreasing)
        self.least = np.minimum.accumulate(self.one_way[::-1])[::-1] if len(o) else self.one_way

    def ok(self, nom, dmax, ss, dist):
        c = self.c
        t = nom - dmax / c.alpha + c.kappa * np.sqrt(np.maximum(ss, 0.0))
        return (t <= c.time - _TOL) & (2.0 * dist <= c.battery - _TOL)

    def first(self) -> tuple:
        last = np.flatnonzero(self.ok(self.nominal, self.d, self.diag, self.d))
        return last, last[:, None], self.nominal[last], self.d[last], self.diag[last]

    def room(self, level: tuple) -> np.ndarray:
        """The time each pattern of the level leaves, its farthest cell's return counted."""
        _, _, nom, _, ss = level
        return self.c.time - _TOL - nom - self.c.kappa * np.sqrt(np.maximum(ss, 0.0))

    def children(self, level: tuple, cap: int, cov: np.ndarray | None = None) -> tuple[np.ndarray, tuple] | None:
        """The next level (each feasible pattern with one cell more) and each new pattern's parent
        (row of level); None past cap patterns to try. cov: the level's patterns' covariance with
        every cell (positions), summed over their cells, if known; then the new level's cells (sets)
        are not built (None)."""
        last, sets, nom, dist, ss = level
        d = self.d
        end = np.minimum(np.searchsorted(self.least, self.room(level), side="right"),
                         np.searchsorted(d, 0.5 * (self.c.battery - _TOL) - dist, side="right"))
        count = np.maximum(end - last - 1, 0)  # positions last+1 .. end-1 may still fit
        if count.sum() > cap:
            return None
        par = np.repeat(np.arange(len(last)), count)
        new = last[par] + 1 + np.arange(len(par)) - np.repeat(np.cumsum(count) - count, count)
        nom2, dist2 = nom[par] + self.nominal[new], dist[par] + d[new]
        # the pattern's covariance with the new cell, summed over its cells
        with_new = self.sigma[sets[par], new[:, None]].sum(axis=1) if cov is None else cov[par, new]
        ss2 = ss[par] + 2.0 * with_new + self.diag[new]
        keep = self.ok(nom2, d[new], ss2, dist2)
        par, new = par[keep], new[keep]
        sets = np.concatenate([sets[par], new[:, None]], axis=1) if cov is None else None
        return par, (new, sets, nom2[keep], dist2[keep], ss2[keep])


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
        self.rhs = np.concatenate([np.zeros(ny), -np.asarray(ep.c, dtype=np.float64) if nz else np.zeros(0),
                                   np.zeros(nk)])
        self.c_fixed = np.concatenate([w.burn * coef[cand], w.burn * np.asarray(ep.obj, dtype=np.float64) if nz else [],
                                       w.base * np.ones(nb), penalty * np.ones(ny)])
        base_lo = np.zeros(nb) if fixed_bases is None else np.asarray(fixed_bases, dtype=np.float64)
        base_hi = np.where(inst.base_safe, 1.0 if fixed_bases is None else base_lo, 0.0)
        self.bounds_rest = ([(0.0, None)] * nz + [(min(lo, hi), hi) for lo, hi in zip(base_lo, base_hi, strict=True)]
                            + [(0.0, None)] * ny)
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
        h.addRows(self.n_rows, np.full(self.n_rows, -inf), self.rhs, ar.nnz, ar.indptr[:-1].astype(np.int32),
                  ar.indices.astype(np.int32), ar.data)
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
        b = x[self.ny + self.nz:self.ny + self.nz + self.nb]
        half = (b > 1e-6) & (b < 1.0 - 1e-6)
        if self.inst.weights.base * float((1.0 - b[half]).sum()) < room:
            return 0
        flown: dict[tuple[int, int], float] = {}
        for (k, pat), v in zip(self.cols, x[self.n0:], strict=False):
            if v > 1e-9:
                for i in pat:
                    flown[i, self.cls[k].j] = flown.get((i, self.cls[k].j), 0.0) + float(v)
        need = self.inst.drops_needed
        new = [(i, j) for (i, j), v in sorted(flown.items())
               if (i, j) not in self.base_row and v > need[i] * b[j] + 1e-6]
        for i, j in new:
            cols = [self.n0 + c for c, (k, pat) in enumerate(self.cols) if self.cls[k].j == j and i in pat]
            idx = np.array([self.ny + self.nz + j] + cols, dtype=np.int32)
            self.h.addRow(-self.inf, 0.0, len(idx), idx, np.array([-float(need[i])] + [1.0] * len(cols)))
            self.base_row[i, j] = self.n_rows + len(self.base_row)
        return len(new)

    def generate(self, lo: np.ndarray, hi: np.ndarray, deadline: float, max_rounds: int = 500,
                 stop: tuple[float, float] | None = None, basis=None, full: bool = False,
                 groups: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
        """Column generation with y in [lo, hi] (over candidate cells) and the group counts in groups
        (lower, upper; None: free): until no column prices out
        (exact classes), the round limit, the deadline, or (stop = (objective, gap)) a bound that
        proves that objective within the gap. basis: an earlier LP basis to start from (a parent
        node's; the columns added since start at their lower bound), else the last LP's. full: no
        partial pricing (`_Class.price`). Returns lp,
        bound (the best Lagrangian bound of the rounds, valid for this y box), last (the last round's),
        rc (y's reduced costs there), y [n_cells], lam, converged, basis (the last LP's)."""
        h = self.h
        h.changeColsBounds(self.ny, np.arange(self.ny, dtype=np.int32), np.asarray(lo, dtype=np.float64),
                           np.asarray(hi, dtype=np.float64))
        if self.groups:
            gl, gu = self.free_groups() if groups is None else groups
            h.changeRowsBounds(len(self.groups), self.group_rows, np.asarray(gl, dtype=np.float64),
                               np.asarray(gu, dtype=np.float64))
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
            rho = np.maximum(marg[self.ny + self.nz:self.ny + self.nz + self.nk], 0.0)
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
            out.update(lp=lp, y=y, lam=x[self.n0:], bound=max(out["bound"], lagrange), last=lagrange,
                       rc=np.asarray(sol.col_dual)[: self.ny], slack=float(x[self.n0 - self.ny:self.n0].sum()))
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


def _deal(inst: SlotInstance, cls: list[_Class], used: list[tuple[int, tuple[int, ...], int]],
          on: set[int] | None = None) -> list[tuple[int, int]]:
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


def need_groups(need: np.ndarray) -> list[np.ndarray]:
    """The groups of `_Master`'s count rows: the positions of the cells that need the same number of
    drops (need), for each number needed by two or more."""
    return [g for g in (np.flatnonzero(need == v) for v in np.unique(need)) if len(g) >= 2]


def _fractional(v: np.ndarray) -> np.ndarray:
    """Where v (y in [0, 1]) is neither 0 nor 1."""
    return (v > 1e-6) & (v < 1 - 1e-6)


def _branch(yc: np.ndarray, lo: np.ndarray, hi: np.ndarray, grp: tuple[np.ndarray, np.ndarray],
            groups: list[np.ndarray], need: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, tuple]]:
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


def pattern_plan(inst: SlotInstance, start: list[tuple[int, int]], *, time_limit: float = 5.0,
                 max_rounds: int = 200, seed: int = 0, fixed_bases: np.ndarray | None = None,
                 gap: float = 1e-3) -> PatternPlan:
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
        kw = dict(seed=seed, fixed_bases=fixed_bases,
                  time_limit=max(0.05, min(share * time_limit, deadline - time.perf_counter())),
                  stop_at=root["bound"] * (1.0 + gap) if root["bound"] > 0 else None)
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
            pairs = solve_columns(inst, cls, master.cols, [], seed=seed, fixed_bases=fixed_bases, fixed_y=np.round(y),
                                  time_limit=max(0.05, min(0.1 * time_limit, deadline - time.perf_counter())))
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
                if (node["y"] is None or not node["converged"] or node["slack"] > 1e-6
                        or rel_gap(best, node["lp"]) <= gap or node["lp"] >= best):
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


class _Background:
    """fn(*args, **kw) in a thread of its own: SCIP solves without holding the GIL, so its integer
    program runs on a second core beside the branch and price. fn takes holder (a dict it puts its
    SCIP model in), so that `stop` can interrupt the solve; join returns fn's result."""

    def __init__(self, fn, *args, **kw):
        import threading

        self.holder: dict = {}
        self.result, self.error = None, None
        self.thread = threading.Thread(target=self._run, args=(fn, args, dict(kw, holder=self.holder)),
                                       daemon=True, name="pyroswarm-columns")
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


def solve_columns(inst: SlotInstance, cls: list[_Class], cols: list[tuple[int, tuple[int, ...]]],
                  start: list[tuple[int, int]], *, time_limit: float, seed: int = 0,
                  fixed_bases: np.ndarray | None = None, fixed_y: np.ndarray | None = None,
                  stop_at: float | None = None, holder: dict | None = None) -> list[tuple[int, int]]:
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
        b[j] = m.addVar(f"b{j}", vtype="B", lb=lo if lo is not None else 0.0,
                        ub=0.0 if not inst.base_safe[j] else (hi if hi is not None else 1.0))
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
    move = scip.quicksum(float(2.0 * w.move * inst.dist_m[list(pat), cls[k].j].sum()) * lam[p]
                         for p, (k, pat) in enumerate(cols))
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
