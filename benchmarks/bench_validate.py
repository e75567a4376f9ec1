"""The validator sweep: every planner on many random slot instances (the tests run 1000).

Uses the same random instances as tests/test_90_plan.py, with a fixed seed per run; every second one
carries the default objective's value-of-the-future terms. Prints the number
of instances, of plans checked and of constraint violations per planner (the target is zero).

    python benchmarks/bench_validate.py [--instances 5000] [--seed 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from pyroswarm.plan.ga import plan_ga  # noqa: E402
from pyroswarm.plan.planners import PLANNERS, plain_mip_cap  # noqa: E402
from pyroswarm.plan.validate import check_plan  # noqa: E402
from pyroswarm.predict.export import ConvexSurrogate  # noqa: E402
from pyroswarm.predict.model import SpreadModel  # noqa: E402
from pyroswarm.predict.picnn import ConvPICNN  # noqa: E402
from test_90_plan import random_instance  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--instances", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    torch.manual_seed(args.seed)
    net = ConvPICNN(25, 1, hidden_u=6, hidden_z=3, layers=2)
    with torch.no_grad():
        for w in net.wy:
            w.weight.copy_(-w.weight.abs())
    sur = ConvexSurrogate.from_model(SpreadModel("sq", net, {}))
    rng = np.random.default_rng(args.seed)
    names = ("mip-ccro", "mip", "benders", "ga", "greedy", "none")
    bad = dict.fromkeys(names, 0)
    flown = dict.fromkeys(names, 0)
    t0 = time.perf_counter()
    for k in range(args.instances):
        inst = random_instance(
            rng,
            sur,
            fires=(0, 7),
            drones=(0, 5),
            bases=(1, 3),
            burn=float(rng.choice([1.0, 30.0, 300.0])),
            future=k % 2 == 1,
        )
        for name in names:
            if name == "ga":
                res = plan_ga(inst, time_limit=20, generations=8, population=16, seed=k)
            else:
                res = PLANNERS[name](inst, time_limit=20)
            cap = plain_mip_cap(inst) if name == "mip" else None
            bad[name] += len(check_plan(inst, res.sorties, chance=name != "mip", sortie_cap=cap))
            flown[name] += len(res.sorties)
    print(f"{args.instances} random instances (seed {args.seed}), {time.perf_counter() - t0:.0f} s\n")
    print("| planner | violations | sorties checked |")
    print("|---|---|---|")
    for name in names:
        print(f"| {name} | {bad[name]} | {flown[name]} |")


if __name__ == "__main__":
    main()
