"""The paper's Table 2 metrics on Scott & Burgan (sb40) fires the predictors never saw, beside the same
models on held-out FBP fires: the shipped models (trained on FBP fires, dataset seed 2026) and any
others given with --models (e.g. trained on `pyroswarm dataset --fuel-system sb40`).

Held-out data: `DataSettings(environments=--envs, fuel_system=...)` at seed --seed. Convex-NN-S is
scored on unquenched pairs, Convex-NN-SQ on all pairs (quenched ones included) with the error of its
predicted burn cost.

    python benchmarks/bench_predict_sb40.py [--envs 16] [--seed 77] [--workers 2] [--models A.pt,B.pt]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pyroswarm.data.dataset import make_dataset
from pyroswarm.data.episodes import DataSettings
from pyroswarm.predict.model import load_model
from pyroswarm.predict.train import evaluate

MODELS = Path(__file__).resolve().parent.parent / "src" / "pyroswarm" / "predict" / "models"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=77)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--models", default="", help="more model files, comma-separated (labelled by file name)")
    args = ap.parse_args()
    data = {
        fs: make_dataset(DataSettings(environments=args.envs, fuel_system=fs), args.seed, workers=args.workers)
        for fs in ("fbp", "sb40")
    }
    print(f"held-out data, seed {args.seed}: " + ", ".join(f"{fs} {ds.n_pairs} pairs" for fs, ds in data.items()))
    print(
        "| model | model file | fires | all-cell sens. / spec. / prec. / acc. | frontier sens. / prec. / IoU "
        "| C_t+1 mean abs. relative error |"
    )
    print("|---|---|---|---|---|---|")
    paths = [("shipped (FBP fires)", MODELS / "convex_nn_s.pt"), ("shipped (FBP fires)", MODELS / "convex_nn_sq.pt")]
    paths += [(Path(p).name, Path(p)) for p in args.models.split(",") if p]
    for trained, path in paths:
        model = load_model(path)
        kind = model.kind
        for fs, ds in data.items():
            r = evaluate(model, ds, quenched=kind == "sq")
            a, f = r["all"], r["frontier"]
            burn = r.get("burn_cost", {}).get("mean_abs_relative_error")
            print(
                f"| Convex-NN-{kind.upper()} | {trained} | {fs} | {a['sensitivity']:.4f} / {a['specificity']:.4f}"
                f" / {a['precision']:.4f} / {a['accuracy']:.4f} | {f['sensitivity']:.4f} / {f['precision']:.4f} "
                f"/ {f['iou']:.4f} | {'–' if burn is None else f'{100 * burn:.1f} %'} |"
            )


if __name__ == "__main__":
    main()
