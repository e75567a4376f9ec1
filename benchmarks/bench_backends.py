"""Sweeps on Ray against the process pool: the same `pyroswarm bench` (100 episodes by default) run
with `--backend process` and `--backend ray` (a local Ray started and stopped by the run, both on
--workers CPUs), wall time of each (Ray's start and stop included) and whether the two episodes.csv
agree apart from their timing columns.

    python benchmarks/bench_backends.py [--seeds 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

from pyroswarm.mission.bench import run_bench

SCENARIOS = ["forest20-a", "forest20-b", "forest20-c", "forest20-d", "sub40-east-wind"]
PLANNERS = ["mip-ccro", "greedy"]


def _rows(path: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith("solve_time")} for r in csv.DictReader(path.open())]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    n = len(SCENARIOS) * len(PLANNERS) * args.seeds
    print(
        f"{n} episodes: {', '.join(SCENARIOS)} x {', '.join(PLANNERS)} x {args.seeds} seeds, {args.workers} workers\n"
    )
    walls, rows = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("process", "ray"):
            out = Path(tmp) / backend
            t0 = time.perf_counter()
            run_bench(out, SCENARIOS, PLANNERS, args.seeds, workers=args.workers, backend=backend)
            walls[backend] = time.perf_counter() - t0
            rows[backend] = _rows(out / "episodes.csv")
    print("| backend | wall time (s) | against the process pool |")
    print("|---|---|---|")
    for b, w in walls.items():
        print(f"| {b} | {w:.1f} | {100 * (w / walls['process'] - 1):+.0f} % |")
    same = rows["process"] == rows["ray"]
    print(f"\nepisodes.csv apart from timings: {'identical' if same else 'DIFFERENT'} ({len(rows['ray'])} rows)")


if __name__ == "__main__":
    main()
