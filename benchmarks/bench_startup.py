"""Start-up: process wall time of short commands, the least of N runs each, beside importing numpy
alone (the floor any numpy engine pays), measured in the same run.

    python benchmarks/bench_startup.py [--runs 12]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLI = [sys.executable, "-m", "pyroswarm"]


def least(cmd: list[str], runs: int) -> float:
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=12)
    n = ap.parse_args().runs
    with tempfile.TemporaryDirectory() as tmp:
        rows = [
            ("python -c 'import numpy' (the floor)", [sys.executable, "-c", "import numpy"]),
            ("pyroswarm --help", CLI + ["--help"]),
            (
                "pyroswarm simulate --instance Sub40x40 --hours 7 (grids written)",
                CLI + ["simulate", "--instance", "Sub40x40", "--hours", "7", "--out", str(Path(tmp) / "o")],
            ),
        ]
        print(f"| command (stderr a pipe, least of {n}) | process wall |")
        print("|---|---|")
        for name, cmd in rows:
            print(f"| {name} | {least(cmd, n):.3f} s |", flush=True)


if __name__ == "__main__":
    main()
