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


def check_plan(inst: SlotInstance, sorties: list[Sortie], *, chance: bool = True,
               sortie_cap: int | None = None) -> list[str]:
    """Every violated constraint, as readable strings (empty = valid).

    Checks availability (fly1-fly2), home base (y), base safety (C8), reachability (C2), whole-cell drops
    (C4: 0 or ceil(g_i) per cell),
    one sortie per drone and cell, sortie order, battery (C1), slot time at nominal delivery times, and
    with `chance` the robust chance constraint's deterministic equivalent (C6 / Proposition 1), or with
    `sortie_cap` the plain MIP's uniform cap on sorties per drone.
    """
    bad: list[str] = []
    alpha = inst.speed_m_per_min
    per_drone: dict[int, list[Sortie]] = {}
    drops = np.zeros(inst.n_cells, dtype=np.int64)
    for s in sorties:
        if not (0 <= s.drone < inst.n_drones and 0 <= s.base < inst.n_bases and 0 <= s.cell < inst.n_cells):
            bad.append(f"sortie {s}: index out of range")
            continue
        if not inst.available[s.drone]:
            bad.append(f"drone {s.drone} is unavailable but flies")
        if s.base != inst.drone_base[s.drone]:
            bad.append(f"drone {s.drone} flies from base {s.base}, its home is {inst.drone_base[s.drone]}")
        if not inst.base_safe[s.base]:
            bad.append(f"base {inst.base_names[s.base]} is within the safe distance of the fire but used")
        if not inst.reach[s.cell, s.base]:
            bad.append(f"cell {s.cell} is not reachable from base {inst.base_names[s.base]}")
        drops[s.cell] += 1
        per_drone.setdefault(s.drone, []).append(s)
    # C4, all-or-nothing: a cell gets exactly the drops that put it out, or none
    wrong = np.flatnonzero((drops > 0) & (drops != inst.drops_needed))
    bad += [f"cell {i} gets {drops[i]} drops: whole-cell quenching needs 0 or {inst.drops_needed[i]}" for i in wrong]
    for l, ss in per_drone.items():
        cells = [s.cell for s in ss]
        if len(set(cells)) != len(cells):
            bad.append(f"drone {l} bombs a cell twice")
        if sorted(s.order for s in ss) != list(range(len(ss))):
            bad.append(f"drone {l}: sortie orders {sorted(s.order for s in ss)} are not 0..{len(ss) - 1}")
        j = int(inst.drone_base[l])
        d = inst.dist_m[cells, j]
        allowed = inst.battery_range_m * inst.battery[l]
        if 2.0 * d.sum() > allowed + TOL:
            bad.append(f"drone {l} flies {2 * d.sum():.0f} m, battery allows {allowed:.0f}")
        last = max(ss, key=lambda s: s.order)
        fly = 2.0 * d.sum() / alpha - inst.dist_m[last.cell, j] / alpha
        a = np.zeros(inst.n_cells)
        a[cells] = 1.0
        nominal = fly + float(a @ inst.mu)
        # the slot minus the overrun the drone carries in (zeta_l)
        slot = float(inst.time_left[l])
        if nominal > slot + TOL:
            bad.append(f"drone {l} needs {nominal:.2f} min at mean delivery times, it has {slot:.2f} of the slot")
        if chance:
            robust = nominal + inst.kappa * float(np.sqrt(max(a @ inst.sigma @ a, 0.0)))
            if robust > slot + TOL:
                bad.append(f"drone {l}: robust time {robust:.2f} min exceeds its {slot:.2f} min of the slot "
                           f"(risk {inst.risk})")
        if sortie_cap is not None and len(ss) > sortie_cap:
            bad.append(f"drone {l} flies {len(ss)} sorties, the uniform cap is {sortie_cap}")
    return bad
