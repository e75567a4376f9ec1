"""Real-size landscapes from files: `pyroswarm simulate` of an 8-hour fire on N x N Cell2Fire instance
folders (Forest.asc, Data.csv, fbp_lookup_table.csv, Weather.csv), wall time and peak memory of the
whole process, beside the line-by-line readers of the release before, measured in the same run.

The folders are Sub40x40 tiled to N x N (its fuels, and its Data.csv rows with their empty and short
fields). Peer, quoted (the Cell2Fire binary is not built by this script): 4.1-5.1 s and 2.2 GB for
the 1000x1000 C-1 case on a 2-core machine like this one.

    python benchmarks/bench_load.py [--sizes 200,1000]   (--sizes 5000: the 24 GB question)
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np

from pyroswarm.fire import io, load_instance
from pyroswarm.fire.landscape import bundled_instance_dir

PEER_1000_S = (4.1, 5.1)

_CHILD = """
import sys, time
t0 = time.perf_counter()
from pyroswarm.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
# VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the parent across exec
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]
print(time.perf_counter() - t0, int(hwm) / 1024, file=sys.stderr)
"""


def make_folder(out: Path, n: int) -> None:
    src = bundled_instance_dir("Sub40x40")
    lines = (src / "Forest.asc").read_text().splitlines()
    header = lines[:6]
    grid = np.array([row.split() for row in lines[6:] if row.strip()], dtype=np.int64)
    reps = -(-n // 40)
    big = np.tile(grid, (reps, reps))[:n, :n]
    header[0], header[1] = f"ncols {n}", f"nrows {n}"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "Forest.asc", "w") as fh:
        fh.write("\n".join(header) + "\n")
        np.savetxt(fh, big, fmt="%d")
    for name in ("fbp_lookup_table.csv", "Weather.csv"):
        (out / name).write_text((src / name).read_text())
    data = (src / "Data.csv").read_text().splitlines()
    rows = np.array(data[1:], dtype=object).reshape(40, 40)
    with open(out / "Data.csv", "w") as fh:
        fh.write(data[0] + "\n" + "\n".join(np.tile(rows, (reps, reps))[:n, :n].reshape(-1)) + "\n")


def run_cli(args: list[str]) -> tuple[float, float]:
    """Process wall time (s, from the interpreter's start) and peak memory (MB) of `pyroswarm ARGS`."""
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _CHILD, *args], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    last = res.stderr.strip().splitlines()[-1].split()
    return wall, float(last[1])


def timed_load(folder: Path, fast: bool) -> float:
    t0 = time.perf_counter()
    if fast:
        load_instance(folder)
    else:
        with (
            mock.patch.object(io, "_fast_grid_body", return_value=None),
            mock.patch.object(io, "FAST_CSV_BYTES", 1 << 62),
        ):
            load_instance(folder)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="200,1000")
    ap.add_argument(
        "--slow-up-to",
        type=int,
        default=1000,
        help="time the line-by-line readers only up to this size (5000x5000 would take minutes)",
    )
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print("| landscape | load, line by line (before) | load, now | `simulate` 8 h, process wall | peak memory | peer |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            folder = Path(tmp) / f"tiled{n}"
            make_folder(folder, n)
            slow = f"{timed_load(folder, fast=False):.2f} s" if n <= args.slow_up_to else "–"
            fast = min(timed_load(folder, fast=True) for _ in range(2 if n <= 1000 else 1))
            ign = (n // 2) * n + n // 2 + 1
            args_k = [
                [
                    "simulate",
                    "--instance",
                    str(folder),
                    "--hours",
                    "8",
                    "--ignition",
                    str(ign),
                    "--hold-weather",
                    "--out",
                    str(Path(tmp) / f"out{n}_{k}"),
                ]
                for k in range(2 if n <= 1000 else 1)
            ]
            runs = [run_cli(a) for a in args_k]
            wall, mem = min(runs)
            peer = f"Cell2Fire {PEER_1000_S[0]}-{PEER_1000_S[1]} s (quoted)" if n == 1000 else ""
            print(f"| {n}x{n} | {slow} | {fast:.2f} s | {wall:.2f} s | {mem:.0f} MB | {peer} |", flush=True)


if __name__ == "__main__":
    main()
