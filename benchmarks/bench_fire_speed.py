"""Speed of the fire engine on 2 cores, next to the Cell2Fire binary's figures.

Peer: the Cell2Fire C++ binary on a 2-core machine like this one, as recorded in
tests/data/cell2fire-reference/README.md and earlier measurements (the binary cannot be built here, so its
figures are quoted, not re-measured): about 1000 Sub40x40 8-h simulations per second without output,
250/s writing hourly CSV grids, and 0.9 s for a 200x200 landscape.

    python benchmarks/bench_fire_speed.py [--runs 1000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from pyroswarm.fire import FireSimulator, constant_weather, homogeneous, load_instance
from pyroswarm.fire.runs import RunSpec, load_weathers, write_run_outputs

PEER_PER_S = 1000.0
PEER_GRIDS_PER_S = 250.0
PEER_200_S = 0.9
PEER_100_S = 0.16  # 100 Sub40x40 8-h runs, random weathers, no output: the binary on this machine kind


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    n = ap.parse_args().runs
    lsc = load_instance("Sub40x40")
    rng = np.random.default_rng(2026)
    ign = [int(c) + 1 for c in rng.choice(np.flatnonzero(lsc.burnable), size=n)]
    wnames = [f"Weathers/Weather{k}.csv" for k in rng.integers(0, 360, size=n)]
    specs = [RunSpec(i, w, 0) for i, w in zip(ign, wnames, strict=True)]
    weathers = load_weathers(lsc, specs, None, False)
    FireSimulator(lsc).run(ign[:2], weathers[:2], 8)  # import and warm up cffdrs once

    print(f"Sub40x40, 8-hour simulations, {n} random ignitions x random Weathers/ files (of 360)\n")
    print(f"{'mode':58s} {'sims/s':>9s}   peer")
    k = min(n, 200)

    def single_cold():
        for i in range(k):
            FireSimulator(lsc).run([ign[i]], weathers[i], 8)  # FBP computed afresh for every run

    t = best_of(single_cold, 1)
    print(f"{'single, one run per call, FBP computed per run':58s} {k / t:9.0f}   {PEER_PER_S:.0f}/s")

    sim = FireSimulator(lsc)
    sim.run(ign, weathers, 8)

    def single_warm():
        for i in range(k):
            sim.run([ign[i]], weathers[i], 8)

    t = best_of(single_warm)
    print(f"{'single, one run per call, FBP cached':58s} {k / t:9.0f}   {PEER_PER_S:.0f}/s")

    def batch_cold():
        FireSimulator(lsc).run(ign, weathers, 8)

    t = best_of(batch_cold)
    print(f"{'batched, all runs in one call, FBP included':58s} {n / t:9.0f}   {PEER_PER_S:.0f}/s")

    def hundred():
        FireSimulator(lsc).run(ign[:100], weathers[:100], 8)

    t = best_of(hundred)
    print(
        f"{'100 runs in one call, FBP included, no output (seconds)':58s} {t:9.3f}   "
        f"{PEER_100_S} s (the binary, same case)"
    )

    with tempfile.TemporaryDirectory() as tmp:

        def batch_grids():
            states = FireSimulator(lsc).run_states(ign, weathers, 8)
            write_run_outputs(Path(tmp), states, {"runs": n})

        t = best_of(batch_grids, 2)
    print(f"{'batched, FBP included, writing 9 hourly CSV grids per run':58s} {n / t:9.0f}   {PEER_GRIDS_PER_S:.0f}/s")

    print("\nHomogeneous C-2, flat, wind 20 km/h from the west, 8 h, one ignition in the centre\n")
    print(f"{'landscape':58s} {'seconds':>9s}   peer")
    for size, peer in ((200, f"{PEER_200_S} s"), (1000, "goal < 2 s")):
        w = constant_weather(20, 270, 90, 60)

        def big(size=size, w=w):
            L = homogeneous(size, size, "C-2")
            FireSimulator(L).run([L.cell_id(size // 2, size // 2)], w, 8)

        t = best_of(big)
        print(f"{f'{size}x{size} (landscape build + FBP + 8 periods)':58s} {t:9.3f}   {peer}")


if __name__ == "__main__":
    main()
