"""A whole-cell local search on the slot objective: the start `mip-ccro` and `benders` hand SCIP.

Quenching is all-or-nothing (C4: a cell gets ceil(g_i) drops, one each from distinct drones, or none),
so a move adds or removes whole cells. Every move keeps battery (C1), the robust slot time (C6) and
one sortie per drone and cell:

- remove a cell: all its drops go (it always stays feasible: C1 and C6 only loosen);
- add a cell: its ceil(g_i) drops from the distinct drones for which one more sortie there is
  cheapest (flying, plus a base's cost if the drone opens it);
- swap: remove one cell and add another with the freed drones (and any others);
- move one drop of a cell from its drone to a cheaper one (same cell, less flying or a base closed).

Each iteration computes the predictor's change for toggling every cell (one sparse pass: a cell
reaches only the units in its receptive field), adds the objective's linear terms (the value of the
future, the value of a cell put out), scores every move, applies the best moves that touch distinct
cells and drones, and checks the real objective by a full forward pass. If that batch made it worse,
the eight best moves are tried one at a time (an add's or a removal's estimate is exact; a swap's is
exact when its two cells do not interact in the predictor). It stops when nothing improves.

No library does this: it is a problem-specific neighbourhood over the planner's own objective
(`Epigraph.changes` and `Epigraph.value` do the predictor's passes).
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import burn_value

_TOL = 1e-9
SWAP_CANDIDATES = 12  # cells tried on each side of a swap (the best to add, the cheapest to remove)


class _Drone:
    """One drone's sorties with the sums its constraints need, and which cells it could still add
    (recomputed only when its sorties change)."""

    def __init__(self, inst: SlotInstance, l: int, cells: list[int], usable: np.ndarray):
        self.l, self.j = l, int(inst.drone_base[l])
        self.cells = list(cells)
        self.d = inst.dist_m[:, self.j]
        self.nominal = 2.0 * self.d / inst.speed_m_per_min + inst.mu  # [I] one sortie's nominal minutes
        self.usable = usable
        self.refresh(inst)

    def refresh(self, inst: SlotInstance) -> None:
        c = np.asarray(self.cells, dtype=np.int64)
        self.dist = float(self.d[c].sum())
        self.nom = float(self.nominal[c].sum())
        self.dmax = float(self.d[c].max()) if c.size else 0.0
        self.s = inst.sigma[:, c].sum(axis=1)  # [I] sum_k in S Sigma[:, k]
        self.ss = float(self.s[c].sum())
        free = self.usable.copy()
        free[c] = False  # x_il is binary: a drone bombs a cell at most once
        self.cand = np.flatnonzero(free)
        self.can_add = np.zeros(inst.n_cells, dtype=bool)
        self.can_add[self.cand[_fits_add(inst, self, self.cand)]] = True

    def time(self, inst, nom, dmax, ss):
        return nom - dmax / inst.speed_m_per_min + inst.kappa * np.sqrt(np.maximum(ss, 0.0))


def _fits_add(inst: SlotInstance, dr: _Drone, cand: np.ndarray) -> np.ndarray:
    """bool [len(cand)]: drone dr can add each candidate cell (C1 battery, C6 robust time)."""
    d = dr.d[cand]
    ok = 2.0 * (dr.dist + d) <= inst.battery_range_m * inst.battery[dr.l] - _TOL
    ss = dr.ss + 2.0 * dr.s[cand] + inst.sigma[cand, cand]
    t = dr.time(inst, dr.nom + dr.nominal[cand], np.maximum(dr.dmax, d), ss)
    return ok & (t <= inst.time_left[dr.l] - _TOL)


def fits(inst: SlotInstance, l: int, cells: list[int]) -> bool:
    """Battery (C1) and the robust slot time (C6) of drone l flying `cells`, farthest last.

    `pyroswarm.plan.validate.check_plan` computes the same on purpose: the validator stays
    independent of the planners it checks."""
    if not cells:
        return True
    j = int(inst.drone_base[l])
    d = inst.dist_m[cells, j]
    if 2.0 * d.sum() > inst.battery_range_m * inst.battery[l]:
        return False
    sub = inst.sigma[np.ix_(cells, cells)]
    t = (2.0 * d.sum() - d.max()) / inst.speed_m_per_min + inst.mu[cells].sum() + inst.kappa * np.sqrt(sub.sum())
    return t <= inst.time_left[l]


def whole_cells(inst: SlotInstance, pairs: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The (drone, cell) pairs of the cells that get exactly their ceil(g) drops (partial cells and
    surplus drops removed), so any feasible plan becomes a whole-cell one."""
    by_cell: dict[int, list[int]] = {}
    for l, i in pairs:
        by_cell.setdefault(int(i), []).append(int(l))
    out = []
    for i, ls in by_cell.items():
        ls = sorted(set(ls), key=lambda l: (inst.dist_m[i, inst.drone_base[l]], l))
        if len(ls) >= inst.drops_needed[i]:
            out += [(l, i) for l in ls[: int(inst.drops_needed[i])]]
    return out


def improve_plan(
    inst: SlotInstance, pairs: list[tuple[int, int]], *, time_limit: float = 2.0, max_iters: int = 1000
) -> list[tuple[int, int]]:
    """Local search from a feasible plan (a list of (drone, cell) pairs; partial cells are removed
    first); returns a whole-cell plan that is feasible and no worse. Deterministic (no random draw,
    no clock unless time_limit is reached)."""
    t0 = time.perf_counter()
    pairs = whole_cells(inst, pairs)
    w = inst.weights
    need = inst.drops_needed.astype(np.int64)
    usable = inst.usable()
    ep = inst.epigraph
    _, coef = inst.linear_burn()
    by: dict[int, list[int]] = {int(l): [] for l in np.flatnonzero(usable.any(axis=0))}
    for l, i in pairs:
        by.setdefault(int(l), []).append(int(i))
    drones = {l: _Drone(inst, l, cs, usable[:, l]) for l, cs in by.items()}
    if not drones:
        return list(pairs)
    drone_ids = sorted(drones)
    y = np.zeros(inst.n_cells)
    holders: dict[int, list[int]] = {}
    base_n = np.zeros(inst.n_bases)
    for dr in drones.values():
        for i in dr.cells:
            y[i] = 1.0
            holders.setdefault(i, []).append(dr.l)
        base_n[dr.j] += len(dr.cells)
    # cells that could ever be put out: enough distinct drones may bomb them
    possible = usable[:, drone_ids].sum(axis=1) >= need

    def objective(y_, base_n_) -> float:
        move = sum(2.0 * w.move * dr.dist for dr in drones.values())
        return w.burn * burn_value(inst, y_)[0] + w.base * (base_n_ > 0).sum() + move

    def add_plan(i: int, base_cnt: np.ndarray, exclude: set[int], extra: dict[int, bool] | None = None):
        """(cost, drones) of the cheapest ceil(g_i) distinct drones that can add cell i, or None.
        extra[l] overrides drone l's can_add (drones freed by a swap)."""
        cost, who = [], []
        for l in drone_ids:
            if l in exclude:
                continue
            dr = drones[l]
            ok = extra[l] if extra is not None and l in extra else dr.can_add[i]
            if not ok:
                continue
            opening = w.base if base_cnt[dr.j] == 0 else 0.0
            cost.append(2.0 * w.move * dr.d[i] + opening)
            who.append(l)
        k = int(need[i])
        if len(who) < k:
            return None
        order = np.argsort(cost, kind="stable")[:k]
        chosen = [who[n] for n in order]
        # two drones of one closed base pay its opening once
        total = sum(2.0 * w.move * drones[l].d[i] for l in chosen)
        total += w.base * len({drones[l].j for l in chosen if base_cnt[drones[l].j] == 0})
        return total, chosen

    cur = objective(y, base_n)
    for _ in range(max_iters):
        if time.perf_counter() - t0 > time_limit:
            break
        cand = np.flatnonzero(possible | (y > 0))
        if ep is not None and cand.size:
            _, dpred = ep.changes(y, cand, 1.0 - y[cand])
        else:
            dpred = np.zeros(cand.size)
        toggle = np.zeros(inst.n_cells)
        toggle[cand] = w.burn * (dpred + coef[cand] * (1.0 - 2.0 * y[cand]))  # change of burn if i flips
        moves = []  # (estimate, [(drone, cell out or -1, cell in or -1), ...])
        # remove a cell
        for i, ls in holders.items():
            saved = sum(2.0 * w.move * drones[l].d[i] for l in ls)
            per_base: dict[int, int] = {}
            for l in ls:
                per_base[drones[l].j] = per_base.get(drones[l].j, 0) + 1
            closing = w.base * sum(1 for j, n in per_base.items() if base_n[j] == n)
            moves.append((toggle[i] - saved - closing, [(l, i, -1) for l in ls]))
        # add a cell
        adds = []
        for i in np.flatnonzero(possible & (y == 0)):
            if toggle[i] >= -_TOL:
                continue
            plan = add_plan(int(i), base_n, set())
            if plan is not None:
                est = toggle[i] + plan[0]
                if est < -_TOL:
                    moves.append((est, [(l, -1, int(i)) for l in plan[1]]))
            adds.append(int(i))
        # swap: remove a cheap cell, add a valuable one it makes room for
        if holders and adds:
            best_add = sorted(adds, key=lambda i: toggle[i])[:SWAP_CANDIDATES]
            rem = sorted(holders, key=lambda i: toggle[i] - sum(2.0 * w.move * drones[l].d[i] for l in holders[i]))
            for i_out in rem[:SWAP_CANDIDATES]:
                ls_out = holders[i_out]
                b2 = base_n.copy()
                for l in ls_out:
                    b2[drones[l].j] -= 1
                for i_in in best_add:
                    extra = {}
                    for l in ls_out:
                        if usable[i_in, l]:
                            cs = [c for c in drones[l].cells if c != i_out]
                            extra[l] = i_in not in cs and fits(inst, l, [*cs, i_in])
                    plan = add_plan(i_in, b2, set(), extra)
                    if plan is None:
                        continue
                    est = (
                        toggle[i_out]
                        + toggle[i_in]
                        + plan[0]
                        - sum(2.0 * w.move * drones[l].d[i_out] for l in ls_out)
                        - w.base * sum(1 for j in range(inst.n_bases) if base_n[j] > 0 and b2[j] == 0)
                    )
                    if est < -_TOL:
                        mv = [(l, i_out, -1) for l in ls_out if l not in plan[1]]
                        mv += [(l, i_out, i_in) if l in ls_out else (l, -1, i_in) for l in plan[1]]
                        moves.append((est, mv))
        # make room: add a valuable cell with drones that each give up one cell for it (a removed
        # cell is lost by all its drones: whole cells)
        if holders and adds:
            for i_in in sorted(adds, key=lambda i: toggle[i])[: 2 * SWAP_CANDIDATES]:
                opts = []  # (cost, drone, cell it gives up or -1)
                for l in drone_ids:
                    dr = drones[l]
                    if not usable[i_in, l] or i_in in dr.cells:
                        continue
                    if dr.can_add[i_in]:
                        opts.append((2.0 * w.move * dr.d[i_in], l, -1))
                        continue
                    best = None
                    for c in dr.cells:
                        if fits(inst, l, [*(x for x in dr.cells if x != c), i_in]):
                            lost = toggle[c] - sum(2.0 * w.move * drones[h].d[c] for h in holders[c])
                            cost = lost + 2.0 * w.move * dr.d[i_in]
                            if best is None or cost < best[0]:
                                best = (cost, l, c)
                    if best is not None:
                        opts.append(best)
                k = int(need[i_in])
                if len(opts) < k:
                    continue
                opts.sort()
                chosen_opts = opts[:k]
                gone = {c for _, _, c in chosen_opts if c >= 0}
                if not gone:
                    continue  # a plain add, scored above
                est = toggle[i_in] + sum(2.0 * w.move * drones[l].d[i_in] for _, l, _ in chosen_opts)
                est += sum(toggle[c] - sum(2.0 * w.move * drones[h].d[c] for h in holders[c]) for c in gone)
                if est < -_TOL:
                    mv = [(l, c, i_in) for _, l, c in chosen_opts]
                    given = {(l, c) for _, l, c in chosen_opts}
                    mv += [(h, c, -1) for c in gone for h in holders[c] if (h, c) not in given]
                    moves.append((est, mv))
        # move one drop of a cell to a cheaper drone
        for i, ls in holders.items():
            for l in ls:
                dr = drones[l]
                closing = w.base if base_n[dr.j] == 1 else 0.0
                for l2 in drone_ids:
                    d2 = drones[l2]
                    if l2 in ls or not d2.can_add[i]:
                        continue
                    opening = w.base if base_n[d2.j] == 0 else 0.0
                    est = 2.0 * w.move * (d2.d[i] - dr.d[i]) + opening - closing
                    if est < -_TOL:
                        moves.append((est, [(l, i, -1), (l2, -1, i)]))
        moves = [mv for mv in moves if mv[0] < -_TOL]
        if not moves:
            break
        moves.sort(key=lambda mv: (mv[0], mv[1]))
        chosen, cells_used, drones_used = [], set(), set()
        for mv in moves:
            ls = {l for l, _, _ in mv[1]}
            touch = {c for _, out, inn in mv[1] for c in (out, inn) if c >= 0}
            if ls & drones_used or touch & cells_used:
                continue
            chosen += mv[1]
            drones_used |= ls
            cells_used |= touch
        improved = False
        for batch in [chosen] + [mv[1] for mv in moves[:8]]:
            saved_cells = {l: list(drones[l].cells) for l, _, _ in batch}
            b2 = base_n.copy()
            for l, out, inn in batch:
                dr = drones[l]
                if out >= 0:
                    dr.cells.remove(out)
                    b2[dr.j] -= 1
                if inn >= 0:
                    dr.cells.append(inn)
                    b2[dr.j] += 1
            feasible = all(fits(inst, l, drones[l].cells) for l in saved_cells)
            if feasible:
                for l in saved_cells:
                    drones[l].refresh(inst)
                h2: dict[int, list[int]] = {}
                for dr in drones.values():
                    for i in dr.cells:
                        h2.setdefault(i, []).append(dr.l)
                y2 = np.zeros(inst.n_cells)
                y2[[i for i, ls in h2.items() if len(ls) == need[i]]] = 1.0
                whole = all(len(ls) == need[i] for i, ls in h2.items())
                new = objective(y2, b2) if whole else np.inf
                if new < cur - _TOL:
                    y, base_n, cur, holders, improved = y2, b2, new, h2, True
                    break
            for l, cs in saved_cells.items():
                drones[l].cells = cs
                drones[l].refresh(inst)
        if not improved:
            break  # the eight best moves' estimates were all wrong: a local optimum for these moves
    return [(l, i) for l, dr in drones.items() for i in dr.cells]
