"""Fidelity of pyroswarm's engine against the real Cell2Fire binary (tests/data/cell2fire-reference).

For each instance: the same 20 ignitions and weather files, 8 hours; mean IoU (Jaccard) of the burned
area per hour 1..8, and of each hour's newly burned cells; plus how closely each of Cell2Fire's
messages' ROS matches pyroswarm's ROS toward the same neighbour. Goal: mean IoU at hour 8 >= 0.97.

    python benchmarks/bench_fire_fidelity.py
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pyroswarm.fire import FireSimulator, load_instance, read_weather
from pyroswarm.fire.compare import hourly_iou
from pyroswarm.fire.engine import NEIGHBOURS

REF = Path(__file__).resolve().parent.parent / "tests" / "data" / "cell2fire-reference"
GOAL = 0.97


def main() -> None:
    print("pyroswarm engine vs Cell2Fire (commit 7316378, --ROS-CV 0), 20 runs per instance, 8 h\n")
    for name in ("Sub20x20", "Sub40x40"):
        with np.load(REF / f"public_c2f_{name}_cv0_first20.npz") as d:
            ref = {k: d[k] for k in d.files}
        lsc = load_instance(name)
        weathers = [read_weather(lsc.resolve(str(w))) for w in ref["weather_file"]]
        sim = FireSimulator(lsc)
        frames = sim.run([int(c) for c in ref["ignition_cell"]], weathers, 8)
        iou = hourly_iou(frames, ref["grids"].astype(bool))
        exact = int(sum(np.array_equal(frames[i], ref["grids"][i].astype(bool)) for i in range(len(frames))))
        print(f"{name}: {exact}/{len(frames)} runs identical in all 9 frames")
        print("  hour              " + " ".join(f"{h:>6d}" for h in range(1, 9)))
        print("  IoU burned area   " + " ".join(f"{v:6.4f}" for v in iou["burned"].mean(0)))
        print("  IoU newly burned  " + " ".join(f"{v:6.4f}" for v in iou["new"].mean(0)))
        h8 = iou["burned"][:, -1].mean()
        print(f"  hour-8 mean IoU {h8:.4f}  (goal >= {GOAL}: {'met' if h8 >= GOAL else 'NOT met'})")
        rel = []
        cache: dict[tuple[int, int], np.ndarray] = {}
        with (REF / f"messages_{name}_first20.csv").open() as fh:
            for row in csv.DictReader(fh):
                i, p = int(row["sim"]), int(row["period"])
                if (i, p) not in cache:
                    cache[i, p] = sim.rates(weathers[i], p)["ros_dir"]
                (r0, c0), (r1, c1) = lsc.rc(int(row["from_cell"])), lsc.rc(int(row["to_cell"]))
                ours = cache[i, p][NEIGHBOURS.index((r1 - r0, c1 - c0)), r0, c0]
                theirs = float(row["ros_m_per_min"])
                rel.append(abs(ours - theirs) / max(abs(theirs), 1e-9))
        rel = np.array(rel)
        print(
            f"  message ROS: {rel.size} messages, relative difference median {np.median(rel):.1e}, "
            f"max {rel.max():.1e} (Cell2Fire prints 6 significant digits)\n"
        )


if __name__ == "__main__":
    main()
