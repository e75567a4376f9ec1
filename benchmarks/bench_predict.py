"""The paper's Table 2 on data the predictors never saw, beside the paper's figures and persistence.

Held-out data: fresh engine episodes on Sub20x20 and Sub40x40 (seed 90210, not the training seed),
and the 40 runs of the real Cell2Fire binary (tests/data/cell2fire-reference, q = 0). Convex-NN-S is
scored on unquenched pairs; Convex-NN-SQ on unquenched pairs (Table 2) and on randomly quenched
pairs (with the error of its predicted burn cost C_t+1). Also: inference time per 40x40 map and the
recorded training time of each model.

    python benchmarks/bench_predict.py [--model-s s] [--model-sq sq] [--envs 12]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from pyroswarm.data.dataset import Dataset, batches, make_dataset
from pyroswarm.data.episodes import DataSettings
from pyroswarm.data.grids import grids_dataset
from pyroswarm.fire import io, load_instance
from pyroswarm.predict.model import load_model
from pyroswarm.predict.train import evaluate

REF = Path(__file__).resolve().parent.parent / "tests" / "data" / "cell2fire-reference"
HELDOUT_SEED = 90210
PAPER = {  # Table 2 of Pan et al.: sensitivity, specificity, precision, accuracy (20x20 / 40x40)
    "s": {"Sub20x20": (0.8214, 0.9963, 0.9777, 0.9788), "Sub40x40": (0.8995, 0.9900, 0.8672, 0.9860)},
    "sq": {"Sub20x20": (0.8605, 0.9925, 0.9528, 0.9808), "Sub40x40": (0.9560, 0.9980, 0.9730, 0.9950)},
}
KEYS = ("sensitivity", "specificity", "precision", "accuracy")


def reference_dataset(name: str) -> Dataset:
    with np.load(REF / f"public_c2f_{name}_cv0_first20.npz") as d:
        grids, ign, wf = d["grids"].astype(bool), d["ignition_cell"], d["weather_file"]
    tmp = Path(tempfile.mkdtemp())
    for k in range(len(ign)):
        io.write_grids(tmp / "Grids" / f"Grids{k + 1}", grids[k])
    (tmp / "runs.csv").write_text("ignition,weather\n" + "".join(f"{c},{w}\n" for c, w in zip(ign, wf, strict=True)))
    return grids_dataset(load_instance(name), tmp / "runs.csv", tmp)


def row(label: str, sc: dict, extra: str = "") -> str:
    return f"| {label} | " + " | ".join(f"{sc[k]:.4f}" for k in KEYS) + f" | {extra} |"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model-s", default="s")
    ap.add_argument("--model-sq", default="sq")
    ap.add_argument("--envs", type=int, default=12, help="held-out environments per instance")
    args = ap.parse_args()
    torch.set_num_threads(2)
    models = {"s": load_model(args.model_s), "sq": load_model(args.model_sq)}
    data = {}
    for name in ("Sub20x20", "Sub40x40"):
        data[name, "engine"] = make_dataset(DataSettings(environments=args.envs, fires=8, quench_variants=2, mix=1.0,
                                                         instances=(name,)), seed=HELDOUT_SEED, workers=2)
        data[name, "cell2fire"] = reference_dataset(name)
    print("All cells (the paper's Table 2): sensitivity | specificity | precision | accuracy\n")
    print("| model, data | sensitivity | specificity | precision | accuracy | frontier sens. / prec. / IoU |")
    print("|---|---|---|---|---|---|")
    for kind in ("s", "sq"):
        for name in ("Sub20x20", "Sub40x40"):
            paper = dict(zip(KEYS, PAPER[kind][name], strict=True))
            print(row(f"paper Convex-NN-{kind.upper()}, {name}", paper))
            for src in ("engine", "cell2fire"):
                sc = evaluate(models[kind], data[name, src], quenched=False)
                f = sc["frontier"]
                beats = all(sc["all"][k] >= paper[k] for k in KEYS)
                print(row(f"pyroswarm Convex-NN-{kind.upper()}, {name} held-out {src}", sc["all"],
                          f"{f['sensitivity']:.4f} / {f['precision']:.4f} / {f['iou']:.4f}"
                          f"{'' if beats else ' (below the paper on some metric)'}"))
                if kind == "s":
                    p = sc["persistence"]
                    print(row(f"persistence, {name} {src}", p["all"],
                              f"{p['frontier']['sensitivity']:.4f} / {p['frontier']['precision']:.4f} / "
                              f"{p['frontier']['iou']:.4f}"))
    print("\nConvex-NN-SQ on held-out engine pairs with random quenching (all pairs, quenched and not):\n")
    print("| data | sensitivity | specificity | precision | accuracy | frontier sens. / prec.; C_t+1 error |")
    print("|---|---|---|---|---|---|")
    for name in ("Sub20x20", "Sub40x40"):
        sc = evaluate(models["sq"], data[name, "engine"], quenched=True)
        bc = sc["burn_cost"]
        print(row(f"{name} held-out engine", sc["all"],
                  f"{sc['frontier']['sensitivity']:.4f} / {sc['frontier']['precision']:.4f}; mean |error| "
                  f"{bc['mean_abs_error']:.2f} cells of {bc['mean_true']:.1f} "
                  f"({100 * bc['mean_abs_relative_error']:.1f} %), bias {bc['mean_error']:+.2f}"))
    print("\nSpeed (2 cores; a lone map at 1 torch thread, batches at 2; best of 3):")
    x, q, *_ = next(batches(data["Sub40x40", "engine"], 64))
    for kind, m in models.items():
        torch.set_num_threads(1)
        m.predict(x[:1], q[:1])
        one = min(_timed(lambda i, m=m: m.predict(x[i % len(x):i % len(x) + 1], q[i % len(x):i % len(x) + 1]), 100)
                  for _ in range(3))
        torch.set_num_threads(2)
        many = min(_timed(lambda i, m=m: m.predict(x, q), 1) for _ in range(3)) / len(x)
        print(f"  Convex-NN-{kind.upper()}: inference {one:.2f} ms per 40x40 map alone, {many:.2f} ms per map in a "
              f"batch of {len(x)} (goal <= 2 ms); trained in {m.meta.get('train_seconds')} s over "
              f"{m.meta.get('epochs')} epochs (goal <= 600 s)")


def _timed(fn, n: int) -> float:
    """Milliseconds per call of fn(i), i = 0..n-1."""
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n * 1000


if __name__ == "__main__":
    main()
