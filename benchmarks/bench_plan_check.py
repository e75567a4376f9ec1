"""What checking a plan costs next to making it: the first slot of a bundled scenario (as `pyroswarm
plan` builds it), each planner (a fast one's best of three), then the check every plan goes through (`check_result`: the
contract, `check_plan`, `score`) timed over many repeats (median).

    python benchmarks/bench_plan_check.py [--scenario patchy100-eight-fires] [--planners greedy,mip-ccro]
                                          [--time-limit 30] [--repeats 200]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from pyroswarm.config import load_scenario
from pyroswarm.mission.world import build_world, default_surrogate, ignite, slot_instance
from pyroswarm.plan.checked import check_result
from pyroswarm.plan.planners import get_planner


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="patchy100-eight-fires")
    ap.add_argument("--planners", default="greedy,greedy-threat,mip,mip-ccro")
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    scn = load_scenario(args.scenario)
    world = build_world(scn)
    n = len(world.drone_base)
    inst = slot_instance(world, ignite(world, args.seed), np.ones(n), np.ones(n, dtype=bool), default_surrogate())
    print(f"{scn.general.name}, slot 0: {inst.n_cells} burning cells, {inst.n_drones} drones, {inst.n_bases} bases")
    print("| planner | sorties | solve (s) | check (ms, median) | check / solve |")
    print("|---|---|---|---|---|")
    for name in args.planners.split(","):
        fn = get_planner(name)
        solve_s = float("inf")
        for _ in range(3):  # a fast planner's best of three, warm; a slow one's single solve
            t0 = time.perf_counter()
            res = fn(inst, time_limit=args.time_limit, gap=1e-3, seed=args.seed)
            solve_s = min(solve_s, time.perf_counter() - t0)
            if solve_s > 1.0:
                break
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            check_result(name, inst, res)
            times.append(time.perf_counter() - t0)
        check_s = statistics.median(times)
        print(f"| {name} | {len(res.sorties)} | {solve_s:.3f} | {1e3 * check_s:.3f} | {check_s / solve_s:.2%} |")


if __name__ == "__main__":
    main()
