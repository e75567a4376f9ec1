"""A local search on the slot objective: the start `mip-ccro` and `benders` hand SCIP.

Greedy fills every drone with the nearest cells it can reach, so it flies too much (in one 104-cell
slot, 145 sorties where the optimum flies 104) and leaves drops on cells where they save little. On
the hard 100-cell slots SCIP's own heuristics then took 5-15 s to find a plan within 0.1 % of its root
bound. This search improves greedy's plan with five kinds of move, all kept within battery (C1), the
robust slot time (C6), the drop caps (C4) and one sortie per drone and cell:

- drop a sortie (it always stays feasible: C1 and C6 only loosen);
- add a sortie;
- swap one of a drone's cells for another;
- give a cell k more drops at once (k = 1, 2, or what completes it) from the k drones for which one
  more drop there is cheapest (adding or swapping);
- a chain: one drone swaps cell i for cell i', and another drone takes over i.

Each iteration computes the predictor's change for every one-cell change of q (one sparse pass: a
cell reaches only the units in its receptive field), scores every move by its separable estimate
(burn change of the cell, plus flying, base and lost-drop costs), applies the best moves that touch
distinct cells and drones, and checks the real objective by a full forward pass. If that batch made
it worse, the eight best moves are tried one at a time (an estimate is exact for a drop or an add,
and for a swap when the two cells do not interact in the predictor). It stops when nothing improves.

No library does this: it is a problem-specific neighbourhood over the planner's own objective
(`Epigraph.changes` and `Epigraph.value` do the predictor's passes).
"""

from __future__ import annotations

import time

import numpy as np

from pyroswarm.plan.instance import SlotInstance

_TOL = 1e-9


class _Drone:
    """One drone's sorties with the sums its constraints need, and which one-cell changes still fit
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
        self.add_ok = _fits_add(inst, self, self.cand)  # [len(cand)]
        self.swap_ok = [_fits_replace(inst, self, k, self.cand) for k in range(len(self.cells))]

    def time(self, inst, nom, dmax, ss):
        return nom - dmax / inst.speed_m_per_min + inst.kappa * np.sqrt(np.maximum(ss, 0.0))


def _fits_add(inst: SlotInstance, dr: _Drone, cand: np.ndarray) -> np.ndarray:
    """bool [len(cand)]: drone dr can add each candidate cell (C1 battery, C6 robust time)."""
    d = dr.d[cand]
    ok = 2.0 * (dr.dist + d) <= inst.battery_range_m * inst.battery[dr.l] - _TOL
    ss = dr.ss + 2.0 * dr.s[cand] + inst.sigma[cand, cand]
    t = dr.time(inst, dr.nom + dr.nominal[cand], np.maximum(dr.dmax, d), ss)
    return ok & (t <= inst.time_left[dr.l] - _TOL)


def _fits_replace(inst: SlotInstance, dr: _Drone, k: int, cand: np.ndarray) -> np.ndarray:
    """bool [len(cand)]: drone dr can swap its k-th cell for each candidate cell."""
    i = dr.cells[k]
    rest = [c for n, c in enumerate(dr.cells) if n != k]
    d = dr.d[cand]
    dmax_rest = float(dr.d[rest].max()) if rest else 0.0
    ok = 2.0 * (dr.dist - dr.d[i] + d) <= inst.battery_range_m * inst.battery[dr.l] - _TOL
    s_rest = dr.s - inst.sigma[:, i]
    ss_rest = dr.ss - 2.0 * dr.s[i] + inst.sigma[i, i]
    ss = ss_rest + 2.0 * s_rest[cand] + inst.sigma[cand, cand]
    t = dr.time(inst, dr.nom - dr.nominal[i] + dr.nominal[cand], np.maximum(dmax_rest, d), ss)
    return ok & (t <= inst.time_left[dr.l] - _TOL)


def improve_plan(inst: SlotInstance, pairs: list[tuple[int, int]], *, time_limit: float = 2.0,
                 max_iters: int = 500) -> list[tuple[int, int]]:
    """Local search from a feasible plan (a list of (drone, cell) pairs); returns a plan that is
    feasible and no worse. Deterministic (no random draw, no clock unless time_limit is reached)."""
    t0 = time.perf_counter()
    if inst.epigraph is None:
        return list(pairs)
    w = inst.weights
    need = inst.drops_needed.astype(np.float64)
    usable = inst.usable()
    ep = inst.epigraph
    by: dict[int, list[int]] = {int(l): [] for l in np.flatnonzero(usable.any(axis=0))}
    for l, i in pairs:
        by.setdefault(int(l), []).append(int(i))
    drones = {l: _Drone(inst, l, cs, usable[:, l]) for l, cs in by.items()}
    if not drones:
        return list(pairs)
    drops = np.zeros(inst.n_cells)
    base_n = np.zeros(inst.n_bases)
    for dr in drones.values():
        for i in dr.cells:
            drops[i] += 1
        base_n[dr.j] += len(dr.cells)

    def objective(drops_, base_n_) -> float:
        move = sum(2.0 * w.move * dr.dist for dr in drones.values())
        return w.burn * ep.value(np.minimum(drops_ / need, 1.0)) + w.base * (base_n_ > 0).sum() + move

    cur = objective(drops, base_n)
    drone_ids = sorted(drones)
    for _ in range(max_iters):
        if time.perf_counter() - t0 > time_limit:
            break
        q = np.minimum(drops / need, 1.0)
        room = (need - drops).astype(np.int64)
        # the predictor's change for one drop less on each bombed cell, and for k more drops on each
        # cell with room, k = 1, 2 and the k that completes it (one sparse pass for all of them)
        cols = [(int(i), -1) for i in np.flatnonzero(drops > 0)]
        cols += [(int(i), k) for i in np.flatnonzero(room > 0) for k in sorted({1, min(2, room[i]), room[i]})]
        ci = np.array([i for i, _ in cols], dtype=np.int64)
        _, delta = ep.changes(q, ci, np.array([min((drops[i] + k) / need[i], 1.0) for i, k in cols]))
        dminus = np.zeros(inst.n_cells)
        gain: dict[tuple[int, int], float] = {}
        gain1 = np.full(inst.n_cells, np.inf)  # gain[i, 1] as an array
        for (i, k), dv in zip(cols, delta, strict=True):
            if k < 0:
                dminus[i] = w.burn * dv
            else:
                gain[i, k] = w.burn * dv
                if k == 1:
                    gain1[i] = w.burn * dv
        moves = []  # (estimate, [(drone, cell out or -1, cell in or -1), ...])
        n_d = len(drone_ids)
        # add[n, c]: drone n adds a sortie to c, whatever c's room (the second leg of a chain);
        # take[n, i]: the cheapest way for drone n to put one more drop on cell i (which has room),
        # adding a sortie or swapping one of its cells for i (how: -1 add, else the cell swapped out)
        add = np.full((n_d, inst.n_cells), np.inf)
        take = np.full((n_d, inst.n_cells), np.inf)
        how = np.full((n_d, inst.n_cells), -1, dtype=np.int64)
        for n, l in enumerate(drone_ids):
            dr = drones[l]
            opening = w.base if base_n[dr.j] == 0 else 0.0
            c = dr.cand[dr.add_ok]
            add[n, c] = 2.0 * w.move * dr.d[c] + opening
            has_room = room[dr.cand] > 0
            c = dr.cand[dr.add_ok & has_room]
            take[n, c] = add[n, c]
            for k, i in enumerate(dr.cells):
                c = dr.cand[dr.swap_ok[k] & has_room]
                cost = dminus[i] + 2.0 * w.move * (dr.d[c] - dr.d[i])
                better = cost < take[n, c]
                take[n, c[better]], how[n, c[better]] = cost[better], i
        if n_d > 1:
            add_order = np.argsort(add, axis=0, kind="stable")
            first, second = add_order[0], add_order[1]
        for n, l in enumerate(drone_ids):
            dr = drones[l]
            closing = w.base if base_n[dr.j] == 1 else 0.0
            has_room = room[dr.cand] > 0
            for k, i in enumerate(dr.cells):
                moves.append((dminus[i] - 2.0 * w.move * dr.d[i] - closing, [(l, i, -1)]))
                if n_d < 2:
                    continue
                # a chain: this drone swaps i for a cell with room, another drone takes over i
                other = int(second[i] if first[i] == n else first[i])
                if not np.isfinite(add[other, i]):
                    continue
                c = dr.cand[dr.swap_ok[k] & has_room]
                if c.size:
                    est = gain1[c] + 2.0 * w.move * (dr.d[c] - dr.d[i]) + add[other, i]
                    best = int(np.argmin(est))
                    if est[best] < -_TOL:
                        moves.append((float(est[best]), [(l, i, int(c[best])), (drone_ids[other], -1, i)]))
        # k more drops on one cell from the k drones for which it is cheapest
        order = np.argsort(take, axis=0, kind="stable")
        csum = np.cumsum(np.take_along_axis(take, order, axis=0), axis=0)
        for (i, k), g in gain.items():
            if k > n_d or not np.isfinite(csum[k - 1, i]):
                continue
            est = g + float(csum[k - 1, i])
            if est < -_TOL:
                moves.append((est, [(drone_ids[n], int(how[n, i]), i) for n in order[:k, i]]))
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
            saved = {l: list(drones[l].cells) for l, _, _ in batch}
            d2, b2 = drops.copy(), base_n.copy()
            for l, out, inn in batch:
                dr = drones[l]
                if out >= 0:
                    dr.cells.remove(out)
                    d2[out] -= 1
                    b2[dr.j] -= 1
                if inn >= 0:
                    dr.cells.append(inn)
                    d2[inn] += 1
                    b2[dr.j] += 1
                dr.refresh(inst)
            new = objective(d2, b2)
            if new < cur - _TOL:
                drops, base_n, cur, improved = d2, b2, new, True
                break
            for l, cs in saved.items():
                drones[l].cells = cs
                drones[l].refresh(inst)
        if not improved:
            break  # the eight best moves' estimates were all wrong: a local optimum for these moves
    return [(l, i) for l, dr in drones.items() for i in dr.cells]
