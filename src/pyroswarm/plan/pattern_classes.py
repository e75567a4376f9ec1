"""Drone classes and their patterns, the pricing side of `pyroswarm.plan.patterns`.

A class is the drones that are interchangeable this slot (same base, battery, working time and
reachable cells); a pattern is one feasible set of cells a drone of the class flies (its robust slot
time and battery, as `pyroswarm.plan.local.fits` checks). `_Class` enumerates a class's patterns
(`_Walk`, level by level: a subset of a feasible pattern is feasible) and prices them at the master's
duals: exactly over the enumeration, or by greedy constructions and a knapsack-bounded search past
it. The master, its branching and the integer program over the columns are in `patterns` and
`pattern_columns`.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from pyroswarm.plan.instance import SlotInstance

SEEDS = 6  # greedy pricing constructions started from each of the most profitable cells
HOT = 20_000  # patterns priced first in a class of more than 4 x HOT (`_Class.price`)
SEARCH_CAP = 500_000  # a bigger class's partial patterns at a level of `_Class.search`, at most
COLUMNS = 5  # columns added per class and round (exact pricing)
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
            t = (
                nom
                + self.nominal
                - np.maximum(dmax, self.d) / self.alpha
                + self.kappa * np.sqrt(np.maximum(new_ss, 0.0))
            )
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

    def _top(
        self, inc: sparse.csr_matrix, val: np.ndarray, rho: float, rows: np.ndarray | None = None
    ) -> list[tuple[int, ...]]:
        """The COLUMNS patterns (rows of inc, sorted cell ids) of largest profit val above rho."""
        top = np.flatnonzero(val > rho + 1e-7)  # the columns that price out: few, so this is faster
        if len(top) > COLUMNS:  # than partitioning all of val
            top = top[np.argpartition(-val[top], COLUMNS - 1)[:COLUMNS]]
        top = top[np.argsort(-val[top], kind="stable")]
        if rows is not None:
            top = rows[top]
            inc = self.inc
        ptr, idx = inc.indptr, inc.indices
        # (greedy constructions' columns as well made the integer programs slower, not better:
        # seeds 2 and 7 of docs/plan.md's goal row took twice as long for the same plans)
        return [tuple(sorted(int(i) for i in self.cells[idx[ptr[p] : ptr[p + 1]]])) for p in top]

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
        end = np.minimum(
            np.searchsorted(self.least, self.room(level), side="right"),
            np.searchsorted(d, 0.5 * (self.c.battery - _TOL) - dist, side="right"),
        )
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
