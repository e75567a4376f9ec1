"""An independent plan validator: numpy only, no solver. Every planner's output goes through it in tests.

Time model of one drone's slot (C6 made concrete): each sortie to cell i from its base j takes
2 D_ij / alpha flying plus tau_i over the target, and the last sortie need not fly back, so
T_l = sum_i (2 D_ij / alpha + tau_i) - D_last / alpha. (The paper's C6 writes 2 tau_i per sortie and
then removes one tau for the last; a drone spends tau once per delivery, so pyroswarm counts it once.)
With tau only known through mean mu and covariance Sigma, the distributionally robust chance
constraint P(T_l <= Delta) >= 1 - delta for every such distribution is exactly
a'mu + kappa sqrt(a' Sigma a) <= Delta - (sum 2 D / alpha - D_last / alpha), kappa = sqrt((1-delta)/delta),
a the 0/1 vector of the drone's targets (El Ghaoui, Oks, Oustry 2003; one-sided Chebyshev bound).
"""

from __future__ import annotations

import numpy as np

from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import Sortie

TOL = 1e-6


def check_plan(
    inst: SlotInstance, sorties: list[Sortie], *, chance: bool = True, sortie_cap: int | None = None
) -> list[str]:
    """Every violated constraint, as readable strings (empty = valid).

    Checks availability (fly1-fly2), home base (y), base safety (C8), reachability (C2), whole-cell drops
    (C4: 0 or ceil(g_i) per cell),
    one sortie per drone and cell, sortie order, battery (C1), slot time at nominal delivery times, and
    with `chance` the robust chance constraint's deterministic equivalent (C6 / Proposition 1), or with
    `sortie_cap` the plain MIP's uniform cap on sorties per drone.
    """
    bad: list[str] = []
    alpha = inst.speed_m_per_min
    rows, listed = [], []
    per_sortie: list[tuple[int, str]] = []  # (place in the plan, what is wrong), said in the plan's order
    for k, s in enumerate(sorties):
        if not (0 <= s.drone < inst.n_drones and 0 <= s.base < inst.n_bases and 0 <= s.cell < inst.n_cells):
            per_sortie.append((k, f"sortie {s}: index out of range"))
            continue
        rows.append((s.drone, s.base, s.cell, s.order))
        listed.append(k)
    # every sortie at once, then every drone at once: a big fire's plan has hundreds of sorties and
    # every plan of every planner is checked before it flies
    x = np.array(rows, dtype=np.int64).reshape(-1, 4)
    dr, ba, ce, od = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
    home = inst.drone_base[dr]
    off = ~inst.available[dr]
    away = ba != home
    unsafe = ~inst.base_safe[ba]
    unreach = ~inst.reach[ce, ba]
    for k in np.flatnonzero(off | away | unsafe | unreach).tolist():
        l, j, at = int(dr[k]), int(ba[k]), listed[k]
        if off[k]:
            per_sortie.append((at, f"drone {l} is unavailable but flies"))
        if away[k]:
            per_sortie.append((at, f"drone {l} flies from base {j}, its home is {inst.drone_base[l]}"))
        if unsafe[k]:
            per_sortie.append((at, f"base {inst.base_names[j]} is within the safe distance of the fire but used"))
        if unreach[k]:
            per_sortie.append((at, f"cell {int(ce[k])} is not reachable from base {inst.base_names[j]}"))
    bad += [m for _, m in sorted(per_sortie, key=lambda e: e[0])]
    # C4, all-or-nothing: a cell gets exactly the drops that put it out, or none
    drops = np.bincount(ce, minlength=inst.n_cells)
    wrong = np.flatnonzero((drops > 0) & (drops != inst.drops_needed))
    bad += [f"cell {i} gets {drops[i]} drops: whole-cell quenching needs 0 or {inst.drops_needed[i]}" for i in wrong]
    if not len(x):
        return bad
    L = inst.n_drones
    n_sorties = np.bincount(dr, minlength=L)
    d = inst.dist_m[ce, home]  # each sortie's one-way distance from its drone's home
    flown = 2.0 * np.bincount(dr, weights=d, minlength=L)
    # the drone's last sortie: its largest order, the first listed among equal ones
    by = np.lexsort((np.arange(len(x)), -od, dr))
    first = np.r_[True, dr[by][1:] != dr[by][:-1]]
    last_d = np.zeros(L)
    last_d[dr[by][first]] = d[by][first]
    # rank of each sortie within its drone in increasing order: the orders must be 0..k-1
    by_order = np.lexsort((od, dr))
    start = np.r_[0, np.cumsum(n_sorties)][dr[by_order]]
    misordered = np.bincount(dr[by_order], weights=od[by_order] != np.arange(len(x)) - start, minlength=L) > 0
    # a (the drone's 0/1 target vector): a'mu and a' Sigma a over its distinct cells, pair by pair
    key = np.unique(dr * inst.n_cells + ce)
    ud, uc = key // inst.n_cells, key % inst.n_cells
    twice = np.bincount(ud, minlength=L) < n_sorties
    mu = np.bincount(ud, weights=inst.mu[uc], minlength=L)
    lo, hi = np.searchsorted(ud, ud, "left"), np.searchsorted(ud, ud, "right")
    size = hi - lo
    p = np.repeat(np.arange(len(key)), size)
    q = lo[p] + np.arange(len(p)) - np.repeat(np.cumsum(size) - size, size)
    quad = np.bincount(ud[p], weights=inst.sigma[uc[p], uc[q]], minlength=L)
    allowed = inst.battery_range_m * inst.battery
    nominal = flown / alpha - last_d / alpha + mu
    robust = nominal + inst.kappa * np.sqrt(np.maximum(quad, 0.0))
    slot = inst.time_left
    for l in dict.fromkeys(dr.tolist()):  # drones in the order they first appear
        if twice[l]:
            bad.append(f"drone {l} bombs a cell twice")
        if misordered[l]:
            orders = sorted(od[dr == l].tolist())
            bad.append(f"drone {l}: sortie orders {orders} are not 0..{len(orders) - 1}")
        if flown[l] > allowed[l] + TOL:
            bad.append(f"drone {l} flies {flown[l]:.0f} m, battery allows {allowed[l]:.0f}")
        # the slot minus the overrun the drone carries in (zeta_l)
        if nominal[l] > slot[l] + TOL:
            bad.append(f"drone {l} needs {nominal[l]:.2f} min at mean delivery times, it has {slot[l]:.2f} of the slot")
        if chance and robust[l] > slot[l] + TOL:
            bad.append(
                f"drone {l}: robust time {robust[l]:.2f} min exceeds its {slot[l]:.2f} min of the slot "
                f"(risk {inst.risk})"
            )
        if sortie_cap is not None and n_sorties[l] > sortie_cap:
            bad.append(f"drone {l} flies {n_sorties[l]} sorties, the uniform cap is {sortie_cap}")
    return bad
