"""Solve time of the slot planners against fire size and fleet size (2 cores), with the gap of GA-free
baselines beside them. First cut: mip-ccro, mip and greedy on Sub40x40 fires after 1..8 hours of
free burn, 3 bases and 20 drones. SOLVER-NOTES.md's naive per-drone model took 24-30 s (or > 300 s
at 1-3 % gap) for 40 cells and 12 drones.

    python benchmarks/bench_plan.py [--time-limit 60]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pyroswarm.data.features import features
from pyroswarm.fire import FireSimulator, load_instance, read_weather
from pyroswarm.mission.world import default_surrogate
from pyroswarm.plan.instance import DeliveryModel, Weights, build_instance
from pyroswarm.plan.planners import PLANNERS, plain_mip_cap
from pyroswarm.plan.validate import check_plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--drones", type=int, default=20)
    args = ap.parse_args()
    lsc = load_instance("Sub40x40")
    sim = FireSimulator(lsc)
    sur = default_surrogate()
    w = read_weather(lsc.resolve("Weathers/Weather45.csv"), hold_last=True)
    base_rc = np.array([[2, 2], [37, 37], [2, 37]])
    drone_base = np.arange(args.drones) % 3
    print(f"Sub40x40, ignition 820, Weathers/Weather45.csv; 3 bases, {args.drones} drones; gap 0.1 %, "
          f"time limit {args.time_limit:g} s\n")
    names = ("mip-ccro", "mip", "greedy")
    print(f"{'hours':>5} {'burning':>7} {'z vars':>6} | " + " | ".join(f"{n:>22}" for n in names))
    st = sim.start([820], w)
    for h in range(1, 9):
        sim.step(st)
        burning = st.burning()[0]
        x = features(sim, st)[0]
        ep = sur.epigraph(x, np.flatnonzero(burning.reshape(-1)), lsc.value)
        inst = build_instance(burning, st.intensity()[0], lsc.cell_size_m, base_rc, ("A", "B", "C"), drone_base,
                              np.ones(args.drones), np.ones(args.drones, dtype=bool), slot_minutes=60,
                              speed_m_per_min=900, battery_range_m=30000, kw_per_drop=4000, safe_distance_m=300,
                              risk=0.05, delivery=DeliveryModel(3.0, 0.4, 300.0), weights=Weights(10.0, 2.0, 0.0005),
                              epigraph=ep)
        cells = []
        for name in ("mip-ccro", "mip", "greedy"):
            t0 = time.perf_counter()
            r = PLANNERS[name](inst, time_limit=args.time_limit, gap=1e-3)
            dt = time.perf_counter() - t0
            bad = check_plan(inst, r.sorties, chance=name != "mip",
                             sortie_cap=plain_mip_cap(inst) if name == "mip" else None)
            cells.append(f"{dt:6.2f} s obj {r.objective:7.2f}{' !' if bad else ''}")
        print(f"{h:5d} {inst.n_cells:7d} {ep.n_z:6d} | " + " | ".join(f"{c:>22}" for c in cells))


if __name__ == "__main__":
    main()
