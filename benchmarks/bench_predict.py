"""The paper's Table 2 on data the predictors never saw, beside the paper's figures and persistence.

Held-out data: fresh engine episodes on Sub20x20 and Sub40x40 (seed 90210, not the training seed),
and the 40 runs of the real Cell2Fire binary (tests/data/cell2fire-reference, q = 0). Convex-NN-S is
scored on unquenched pairs; Convex-NN-SQ on unquenched pairs (Table 2) and on randomly quenched
pairs (with the error of its predicted burn cost C_t+1). Also: inference time per 40x40 map and the
recorded training time of each model.

With `--real FOLDER[,FOLDER]` (Cell2Fire instance folders), the same scores on engine episodes on
those landscapes, each environment a crop around a random burnable cell (`DataSettings.window`), and
for Convex-NN-SQ, here and on Sub40x40 beside: the ratio of its predicted C_t+1 (and of the newly
burned part) to the engine's, pair by pair; and its error on the decisive cells, the burning cells of
the front: the change in C_t+1 from quenching one of them alone, predicted against the engine's (one
period with and without that cell put out), as mean absolute error, bias and Spearman correlation
(pooled, and within each fire-hour, the ranking a planner acts on), and the share of the best
single-cell saving that the cell it predicts best gets. Both on fresh states (as the
training pairs are) and on states that carry cells put out in earlier hours (as a mission's do),
there also with those cells encoded as cells without fuel (`quenched_as_nonfuel`, which `features`
now does itself, so the two columns agree on this checkout; on an older one they show the change).
`--train-data FILE` adds how many of their cells have features outside that dataset's range.

With `--mission SCENARIO[,SCENARIO]`, one mip-ccro episode of each, slot by slot: the plan's
predicted C_t+1 against the slot's, as shipped and with `quenched_as_nonfuel`.

    python benchmarks/bench_predict.py [--model-s s] [--model-sq sq] [--envs 12] [--workers 2]
        [--real FOLDER,FOLDER [--real-envs 4] [--window 80] [--cells 12] [--train-data FILE]]
        [--mission SCENARIO,SCENARIO] [--only-real]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from pyroswarm.data.dataset import Dataset, batches, make_dataset
from pyroswarm.data.episodes import HOURS, DataSettings, build_environment, environment_specs, history_quench
from pyroswarm.data.features import CHANNELS, features, target
from pyroswarm.data.grids import grids_dataset
from pyroswarm.fire import io, load_instance
from pyroswarm.fire.engine import NEIGHBOURS, QUENCHED, FireSimulator
from pyroswarm.predict.model import load_model
from pyroswarm.predict.train import evaluate

REF = Path(__file__).resolve().parent.parent / "tests" / "data" / "cell2fire-reference"
HELDOUT_SEED = 90210
BURNABLE_CH = CHANNELS.index("burnable")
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
    ap.add_argument("--workers", type=int, default=2, help="processes making the engine episodes")
    ap.add_argument("--real", default="", help="Cell2Fire instance folders, comma-separated")
    ap.add_argument("--real-envs", type=int, default=4, help="environments (crops) per real folder")
    ap.add_argument("--window", type=int, default=80, help="side of a real landscape's crop, cells")
    ap.add_argument("--cells", type=int, default=12, help="decisive cells tried per fire and hour (at most)")
    ap.add_argument("--only-real", action="store_true", help="skip the Sub20x20 / Sub40x40 tables")
    ap.add_argument(
        "--mission",
        default="",
        help="scenario files, comma-separated: mip-ccro's predicted C_t+1 "
        "against the slot's, slot by slot, with the shipped encoding and with quenched_as_nonfuel",
    )
    ap.add_argument(
        "--train-data",
        default="",
        help="a training dataset file: with --real, how many cells of "
        "the real landscapes have features outside its range",
    )
    args = ap.parse_args()
    torch.set_num_threads(2)
    models = {"s": load_model(args.model_s), "sq": load_model(args.model_sq)}
    real = [f for f in args.real.split(",") if f]
    if real:
        real_section(models, real, args)
    for scn in (f for f in args.mission.split(",") if f):
        mission_section(scn, args.model_sq)
    if args.only_real:
        return
    data = {}
    for name in ("Sub20x20", "Sub40x40"):
        data[name, "engine"] = make_dataset(
            DataSettings(environments=args.envs, fires=8, quench_variants=2, mix=1.0, instances=(name,)),
            seed=HELDOUT_SEED,
            workers=args.workers,
        )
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
                print(
                    row(
                        f"pyroswarm Convex-NN-{kind.upper()}, {name} held-out {src}",
                        sc["all"],
                        f"{f['sensitivity']:.4f} / {f['precision']:.4f} / {f['iou']:.4f}"
                        f"{'' if beats else ' (below the paper on some metric)'}",
                    )
                )
                if kind == "s":
                    p = sc["persistence"]
                    print(
                        row(
                            f"persistence, {name} {src}",
                            p["all"],
                            f"{p['frontier']['sensitivity']:.4f} / {p['frontier']['precision']:.4f} / "
                            f"{p['frontier']['iou']:.4f}",
                        )
                    )
    print("\nConvex-NN-SQ on held-out engine pairs with random quenching (all pairs, quenched and not):\n")
    print("| data | sensitivity | specificity | precision | accuracy | frontier sens. / prec.; C_t+1 error |")
    print("|---|---|---|---|---|---|")
    for name in ("Sub20x20", "Sub40x40"):
        sc = evaluate(models["sq"], data[name, "engine"], quenched=True)
        bc = sc["burn_cost"]
        print(
            row(
                f"{name} held-out engine",
                sc["all"],
                f"{sc['frontier']['sensitivity']:.4f} / {sc['frontier']['precision']:.4f}; mean |error| "
                f"{bc['mean_abs_error']:.2f} cells of {bc['mean_true']:.1f} "
                f"({100 * bc['mean_abs_relative_error']:.1f} %), bias {bc['mean_error']:+.2f}",
            )
        )
    print("\nSpeed (2 cores; a lone map at 1 torch thread, batches at 2; best of 3):")
    x, q, *_ = next(batches(data["Sub40x40", "engine"], 64))
    for kind, m in models.items():
        torch.set_num_threads(1)
        m.predict(x[:1], q[:1])
        one = min(
            _timed(lambda i, m=m: m.predict(x[i % len(x) : i % len(x) + 1], q[i % len(x) : i % len(x) + 1]), 100)
            for _ in range(3)
        )
        torch.set_num_threads(2)
        many = min(_timed(lambda i, m=m: m.predict(x, q), 1) for _ in range(3)) / len(x)
        print(
            f"  Convex-NN-{kind.upper()}: inference {one:.2f} ms per 40x40 map alone, {many:.2f} ms per map in a "
            f"batch of {len(x)} (goal <= 2 ms); trained in {m.meta.get('train_seconds')} s over "
            f"{m.meta.get('epochs')} epochs (goal <= 600 s)"
        )


def real_settings(name: str, args) -> DataSettings:
    """Held-out engine environments on one landscape: a real folder (crops) or a bundled instance."""
    if Path(name).is_dir():
        return DataSettings(
            environments=args.real_envs,
            fires=8,
            quench_variants=2,
            mix=1.0,
            instances=(),
            real=(name,),
            window=args.window,
        )
    return DataSettings(environments=args.real_envs, fires=8, quench_variants=2, mix=1.0, instances=(name,))


def front_cells(burning: np.ndarray, open_: np.ndarray) -> np.ndarray:
    """Flat indices of the burning cells with an unburned burnable neighbour."""
    h, w = burning.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = open_
    near = np.zeros_like(burning)
    for dr, dc in NEIGHBOURS:
        near |= pad[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
    return np.flatnonzero(burning & near)


NOT_FUEL_LIKE = [CHANNELS.index(c) for c in CHANNELS if c not in ("slope_e", "slope_n", "wind_e", "wind_n")]


def quenched_as_nonfuel(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """A proposed encoding of the state: a cell put out earlier as a cell without fuel (the engine never
    lets it burn again, and it is 0 in the target), in place of `features`' burned-out cell."""
    x = x.copy()
    mask = cells == QUENCHED
    x[:, NOT_FUEL_LIKE] *= ~mask[:, None]
    return x


def walk(model, settings: DataSettings, seed: int, cells: int, history: bool, encode: bool) -> dict[str, np.ndarray]:
    """Engine episodes of the environments of `settings` (fires from random burnable cells), scored
    at each fire and hour: predicted and engine C_t+1 without quenching (total, and the cells never
    ignited before: new burn), and for up to `cells` front cells drawn at random the change in C_t+1
    from quenching that cell alone (one period from the same state with and without it).

    history: after each hour, 70 % of the fires have a few burning cells put out for good
    (`history_quench`), as drones do in a mission, so later states hold cells quenched earlier (the
    shipped training pairs never do). encode: features through `quenched_as_nonfuel`."""
    rng = np.random.default_rng(seed)
    out: dict[str, list] = {
        k: [] for k in ("pred_total", "true_total", "pred_new", "true_new", "pred", "true", "group", "quenched")
    }
    g = 0
    for spec in environment_specs(settings, seed):
        lsc, weather = build_environment(spec)
        weather = replace(weather, hold_last=True)
        sim = FireSimulator(lsc)
        value = lsc.value.reshape(lsc.rows, lsc.cols)
        burnable = lsc.burnable.reshape(lsc.rows, lsc.cols)
        ign = (rng.choice(np.flatnonzero(lsc.burnable), size=settings.fires) + 1).tolist()
        state = sim.start(ign, weather)
        for _ in range(HOURS):
            for b in np.flatnonzero(state.any_burning()):
                one = state.take([b])
                now = one.cells()[0]
                front = front_cells(one.burning()[0], burnable & (now == 0))
                front = rng.choice(front, size=min(cells, front.size), replace=False)
                n = front.size
                q = np.zeros((n + 1, lsc.rows, lsc.cols), dtype=np.float32)
                q[np.arange(1, n + 1), *np.divmod(front, lsc.cols)] = 1.0
                x = features(sim, one)
                if encode:
                    x = quenched_as_nonfuel(x, one.cells())
                p = model.predict(np.repeat(x, n + 1, axis=0), q)
                c_pred = (p * value).sum(axis=(1, 2))
                trial = one.take(np.zeros(n + 1, dtype=np.int64))
                sim.quench(trial, q >= 1.0)
                sim.step(trial)
                y = target(trial)
                c_true = (y * value).sum(axis=(1, 2))
                fresh = value * ~one.ever_ignited()[0]
                out["pred_total"].append(c_pred[0])
                out["true_total"].append(c_true[0])
                out["pred_new"].append((p[0] * fresh).sum())
                out["true_new"].append((y[0] * fresh).sum())
                out["quenched"].append(int((now == QUENCHED).sum()))
                out["pred"].append(c_pred[1:] - c_pred[0])
                out["true"].append(c_true[1:] - c_true[0])
                out["group"].append(np.full(n, g))
                g += 1
            if not state.any_burning().any():
                break
            if history:
                sim.quench(state, history_quench(state, 0.7, rng))
            sim.step(state)
    return {
        k: np.concatenate(v) if k in ("pred", "true", "group") else np.asarray(v, dtype=np.float64)
        for k, v in out.items()
    }


def ratio_row(label: str, d: dict[str, np.ndarray]) -> str:
    tot = d["pred_total"] / np.maximum(d["true_total"], 1e-9)
    keep = d["true_new"] > 0
    new = d["pred_new"][keep] / d["true_new"][keep]
    return (
        f"| {label} | {len(tot)} | {d['quenched'].mean():.1f} | {tot.mean():.2f} | {np.median(tot):.2f} | "
        f"{tot.max():.2f} | {new.mean():.2f} | {np.median(new):.2f} | {new.max():.2f} |"
    )


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation (scipy's when present); nan when either side is constant."""
    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    try:
        from scipy.stats import spearmanr
    except ImportError:

        def rank(v):
            order = np.argsort(v, kind="stable")
            r = np.empty(len(v))
            r[order] = np.arange(len(v))
            for u in np.unique(v):  # ties share their mean rank
                r[v == u] = r[v == u].mean()
            return r

        return float(np.corrcoef(rank(a), rank(b))[0, 1])
    return float(spearmanr(a, b).statistic)


def decisive_row(label: str, d: dict[str, np.ndarray]) -> str:
    err = d["pred"] - d["true"]
    within = [spearman(d["pred"][d["group"] == g], d["true"][d["group"] == g]) for g in np.unique(d["group"])]
    within = np.array([r for r in within if np.isfinite(r)])
    # a planner with one drop takes the cell it predicts saves most: what share of the best saving is that
    got = []
    for g in np.unique(d["group"]):
        pr, tr = d["pred"][d["group"] == g], d["true"][d["group"] == g]
        if len(tr) > 1 and tr.min() < tr.max():
            got.append(tr[np.argmin(pr)] / tr.min())
    return (
        f"| {label} | {len(err)} | {d['true'].mean():+.2f} | {d['pred'].mean():+.2f} | {np.abs(err).mean():.2f} | "
        f"{err.mean():+.2f} | {spearman(d['pred'], d['true']):.3f} | "
        f"{(np.median(within) if within.size else float('nan')):.3f} ({within.size}) | "
        f"{(np.mean(got) if got else float('nan')):.3f} ({len(got)}) |"
    )


def feature_ranges(train: Dataset, data: dict[str, Dataset], label: dict[str, str]) -> None:
    """Per channel, the share of burnable cells of each landscape's pairs outside the 0.1-99.9 %
    range of the training pairs' burnable cells (the fuel-group one-hots only say which group)."""

    def stacks(ds):
        out = []
        for x, *_ in batches(ds, 64, quenched=False):
            out.append(np.moveaxis(x, 1, 0)[:, x[:, BURNABLE_CH] > 0.5])
        return np.concatenate(out, axis=1)

    ref = stacks(train)
    lo, hi = np.percentile(ref, 0.1, axis=1), np.percentile(ref, 99.9, axis=1)
    chans = [
        c
        for c in range(len(CHANNELS))
        if CHANNELS[c] not in ("burnable", "conifer", "deciduous", "mixedwood", "grass", "slash")
    ]
    print(
        "\nFeatures outside the training data's range (0.1-99.9 percentiles over its burnable cells), share of "
        "the burnable cells of each landscape's pairs, %\n"
    )
    print("| landscape | " + " | ".join(CHANNELS[c] for c in chans) + " |")
    print("|---|" + "---|" * len(chans))
    for n, ds in data.items():
        v = stacks(ds)
        out = [(100 * ((v[c] < lo[c] - 1e-6) | (v[c] > hi[c] + 1e-6)).mean()) for c in chans]
        print(f"| {label[n]} | " + " | ".join(f"{o:.1f}" for o in out) + " |")
    print("| training range | " + " | ".join(f"{lo[c]:.2f}..{hi[c]:.2f}" for c in chans) + " |")


def mission_section(scenario: str, model_sq: str) -> None:
    """One mip-ccro episode (seed 0; the surrogate of `model_sq`, written beside it by `pyroswarm train`)
    twice: as shipped, and with the planner's
    features passed through `quenched_as_nonfuel`. Per slot: the plan's predicted C_t+1 (slots.csv's
    predicted_next) against the slot's (actual_next: burning or burned out, not put out)."""
    from pyroswarm.cli_data import surrogate_path
    from pyroswarm.data import features as feat
    from pyroswarm.mission.episode import run_episode
    from pyroswarm.predict.export import ConvexSurrogate

    surrogate = "default" if model_sq == "sq" else ConvexSurrogate.load(surrogate_path(model_sq))
    shipped = feat.features
    runs = {}
    for name, fn in (
        ("shipped", shipped),
        ("no fuel", lambda sim, st: quenched_as_nonfuel(shipped(sim, st), st.cells())),
    ):
        feat.features = fn  # world.slot_instance imports it at each call
        try:
            runs[name] = run_episode(scenario, "mip-ccro", 0, surrogate=surrogate).slots
        finally:
            feat.features = shipped
    print(
        f"\nmip-ccro on {Path(scenario).name}: predicted C_t+1 of the plan / the slot's, quenched cells as "
        f"shipped (burned) and as no fuel\n"
    )
    print(
        "| slot | burning | put out before the slot | actual C_t+1 | shipped: predicted | ratio | "
        "no fuel: predicted | ratio | same plan (cells put out) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    before = 0
    for a, b in zip(runs["shipped"], runs["no fuel"], strict=False):

        def ratio(x, s=a):
            return f"{x.predicted_next:.1f} | {x.predicted_next / max(s.actual_next, 1e-9):.2f}"

        print(
            f"| {a.slot} | {a.burning} | {before} | {a.actual_next:.1f} | {ratio(a)} | {ratio(b, b)} | "
            f"{'yes' if a.quenched == b.quenched and a.actual_next == b.actual_next else 'no'} |"
        )
        before += a.quenched


def unquenched_pairs(ds: Dataset) -> int:
    return int(sum((~(e["q"].reshape(len(e["q"]), -1) > 0).any(axis=1)).sum() for e in ds.envs))


def real_section(models: dict, real: list[str], args) -> None:
    names = [*real, "Sub40x40"]
    data = {n: make_dataset(real_settings(n, args), seed=HELDOUT_SEED, workers=args.workers) for n in names}
    label = {n: Path(n).name if Path(n).is_dir() else f"{n} (bundled, for comparison)" for n in names}
    print(
        f"Real landscapes: {args.real_envs} environments per landscape (crops of {args.window}x{args.window} "
        f"cells on the real folders), 8 fires each, seed {HELDOUT_SEED}; unquenched pairs\n"
    )
    print(
        "| model, landscape (pairs) | sensitivity | specificity | precision | accuracy | frontier sens. / prec. / IoU |"
    )
    print("|---|---|---|---|---|---|")
    for n in names:
        for kind in ("s", "sq"):
            sc = evaluate(models[kind], data[n], quenched=False)
            f = sc["frontier"]
            print(
                row(
                    f"Convex-NN-{kind.upper()}, {label[n]} ({unquenched_pairs(data[n])})",
                    sc["all"],
                    f"{f['sensitivity']:.4f} / {f['precision']:.4f} / {f['iou']:.4f}",
                )
            )
        p = sc["persistence"]
        print(
            row(
                f"persistence, {label[n]}",
                p["all"],
                f"{p['frontier']['sensitivity']:.4f} / {p['frontier']['precision']:.4f} / {p['frontier']['iou']:.4f}",
            )
        )
    if args.train_data:
        from pyroswarm.data.dataset import load_dataset

        feature_ranges(load_dataset(args.train_data), data, label)
    cases = (
        ("fresh states", False, False),
        ("quench history", True, False),
        ("quench history, quenched cells as no fuel", True, True),
    )
    walks = {
        (n, c[0]): walk(models["sq"], real_settings(n, args), HELDOUT_SEED, args.cells, c[1], c[2])
        for n in names
        for c in cases
    }
    print(
        "\nConvex-NN-SQ: predicted / engine C_t+1 at each fire and hour, no quenching in the hour (total; new "
        "burn = the cells never ignited before)\n"
    )
    print(
        "| landscape, states | fire-hours | cells quenched earlier, mean | total: mean | median | max | "
        "new burn: mean | median | max |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for n in names:
        for c in cases:
            print(ratio_row(f"{label[n]}, {c[0]}", walks[n, c[0]]))
    print(
        f"\nConvex-NN-SQ on decisive cells: change in C_t+1 from quenching one front cell (up to {args.cells} "
        f"a fire and hour), predicted against the engine\n"
    )
    print(
        "| landscape, states | cells | engine change, mean | predicted, mean | mean abs. error | bias | "
        "Spearman pooled | Spearman within a fire-hour, median (fire-hours) | best saving captured by the "
        "predicted best cell, mean (fire-hours with a choice) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for n in names:
        for c in cases:
            print(decisive_row(f"{label[n]}, {c[0]}", walks[n, c[0]]))
    print()


def _timed(fn, n: int) -> float:
    """Milliseconds per call of fn(i), i = 0..n-1."""
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n * 1000


if __name__ == "__main__":
    main()
