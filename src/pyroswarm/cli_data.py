"""The engine and predictor commands of `pyroswarm`: `simulate` (fires on an instance, Cell2Fire-style
grids, burn probability), `dataset`, `train` and `evaluate` (the spread predictors)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pyroswarm import __version__
from pyroswarm.errors import InputError
from pyroswarm.progress import log, progress_bar

MAX_GRID_FILES = 100_000  # simulate: grid files written in all, unless --no-limits
MAX_STATE_BYTES = 4e9  # simulate: cell states held in memory (one byte per cell and hour), unless --no-limits


# -- simulate -------------------------------------------------------------------------------------
def cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from pyroswarm.fire import EngineSettings, load_instance
    from pyroswarm.fire.runs import (
        RunSpec,
        default_ignition,
        load_weathers,
        read_runs_csv,
        simulate_runs,
        specs_config,
        write_run_outputs,
    )

    if args.hours < 0:
        raise InputError(f"--hours must be >= 0, got {args.hours}")
    from pyroswarm.outputs import check_output_folder, staged_output

    if args.runs and args.ignition is not None:
        raise InputError("--ignition and --runs exclude each other (give ignitions in the runs file)")
    moisture = None
    if args.fuel_moisture is not None:
        if args.fuel_system != "sb40":
            raise InputError(
                "--fuel-moisture applies to --fuel-system sb40 only (FBP takes its moisture from the "
                "weather's FFMC and BUI)"
            )
        from pyroswarm.fire.sb40 import parse_moisture

        moisture = parse_moisture(args.fuel_moisture, "--fuel-moisture")
    settings = EngineSettings(ros_cv=args.ros_cv, moisture=moisture)
    landscape = load_instance(args.instance, fuel_system=args.fuel_system)
    inputs = [landscape.folder, args.runs, args.weather and landscape.resolve(args.weather)]
    check_output_folder(args.out, inputs=inputs)
    if args.runs:
        specs = read_runs_csv(args.runs, landscape, args.seed)
    else:
        ign = args.ignition
        if ign is None:
            ign = default_ignition(landscape, np.random.default_rng(args.seed))
        else:
            landscape.check_ignition(ign, where="--ignition")
        specs = [RunSpec(ign, None, args.seed)]
    files = len(specs) * (args.hours + 1)
    size = files * landscape.rows * landscape.cols  # bytes of the cell states kept in memory
    if not args.no_limits and (files > MAX_GRID_FILES or size > MAX_STATE_BYTES):
        raise InputError(
            f"{len(specs)} run(s) x {args.hours + 1} hourly grids would write {files:,} grid files "
            f"and hold {size / 1e9:.1f} GB of cell states (limits {MAX_GRID_FILES:,} files, "
            f"{MAX_STATE_BYTES / 1e9:g} GB); fewer --hours or runs, or --no-limits to go past them"
        )
    weathers = load_weathers(landscape, specs, args.weather, args.hold_weather)
    t0 = time.perf_counter()
    with progress_bar() as bar:
        task = bar.add_task(
            f"simulating {len(specs)} fire(s) on {landscape.name}", total=args.hours * ((len(specs) + 511) // 512)
        )
        states = simulate_runs(landscape, specs, weathers, args.hours, settings, on_period=lambda t: bar.advance(task))
    sim_s = time.perf_counter() - t0
    out = Path(args.out)
    config = {
        "command": "simulate",
        "pyroswarm": __version__,
        "instance": str(args.instance),
        "hours": args.hours,
        "ros_cv": args.ros_cv,
        "hold_weather": args.hold_weather,
        "weather_override": args.weather,
        "fuel_system": args.fuel_system,
        "fuel_moisture": moisture.name if moisture is not None else None,
        "grid_numbering": args.grid_numbering,
        "final_grid": args.final_grid,
        "burn_probability": args.burn_probability,
        "grids": args.grids,
        "runs": specs_config(specs),
    }
    # grids, simulate.json and animations swap in as one folder: never new grids beside old GIFs
    with staged_output(out, inputs=inputs, command="simulate") as tmp:
        with progress_bar() as bar:
            task = bar.add_task("writing grids", total=len(specs))
            write_run_outputs(
                tmp,
                states,
                config,
                on_run=lambda k: bar.advance(task),
                numbering=args.grid_numbering,
                final=args.final_grid,
                grids=args.grids,
            )
        if args.gif:
            from pyroswarm.report.animation import write_gifs

            write_gifs(tmp, states)
        bp_files = []
        if args.burn_probability:
            from pyroswarm.fire.runs import burn_probability, write_burn_probability

            bp_files = write_burn_probability(tmp, burn_probability(states), landscape, len(specs))
    from pyroswarm.fire.engine import burned_mask

    burned = burned_mask(states[:, -1]).reshape(len(specs), -1).sum(1)
    wrote = ([str(out / "Grids")] if args.grids != "none" else []) + bp_files + [str(out / "simulate.json")]
    log(f"simulated {len(specs)} fire(s) x {args.hours} h in {sim_s:.2f} s; wrote {', '.join(wrote)}")
    for k, (s, b) in enumerate(zip(specs, burned, strict=True)):
        if k < 10 or k == len(specs) - 1:
            print(
                f"run {k + 1}: ignition {s.ignition}, weather {s.weather or args.weather or 'Weather.csv'}, "
                f"burned {int(b)} cells after {args.hours} h"
            )
        elif k == 10:
            print("...")
    return 0


# -- dataset / train / evaluate ------------------------------------------------------------------
def cmd_dataset(args: argparse.Namespace) -> int:
    from pyroswarm.data.dataset import make_dataset
    from pyroswarm.data.episodes import DataSettings

    settings = DataSettings(
        environments=args.environments,
        fires=args.fires,
        quench_variants=args.quench_variants,
        kw_per_drop=args.kw_per_drop,
        quench=args.quench,
        fuel_system=args.fuel_system,
    )
    from pyroswarm.outputs import check_output_file
    from pyroswarm.parallel import check_backend

    check_output_file(args.out)
    check_backend(args.backend, args.address)
    t0 = time.perf_counter()
    with progress_bar() as bar:
        task = bar.add_task("simulating environments", total=settings.environments)
        ds = make_dataset(
            settings,
            args.seed,
            workers=args.workers,
            on_env=lambda: bar.advance(task),
            backend=args.backend,
            address=args.address,
        )
    ds.save(args.out)
    print(f"wrote {args.out}: {len(ds.envs)} environments, {ds.n_pairs} pairs ({time.perf_counter() - t0:.1f} s)")
    return 0


def _need_torch(command: str) -> None:
    """train and evaluate run the networks in PyTorch, an optional extra (planning reads the numpy
    surrogate and needs no torch)."""
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise InputError(
            f"{command} needs PyTorch, which is not installed: pip install 'pyroswarm[train]' "
            f"(the CPU build: torch==2.13.0)"
        )


def cmd_train(args: argparse.Namespace) -> int:
    _need_torch("train")
    from pyroswarm.data.dataset import load_dataset
    from pyroswarm.outputs import check_output_file
    from pyroswarm.predict.train import train_model

    check_output_file(args.out, inputs=[args.data])
    if args.model == "sq":
        check_output_file(surrogate_path(args.out), inputs=[args.data])
    _torch_threads()
    ds = load_dataset(args.data)
    with progress_bar() as bar:
        task = bar.add_task(f"training Convex-NN-{args.model.upper()}", total=args.epochs)

        def on_epoch(epoch, train_loss, val_loss):
            bar.update(
                task, completed=epoch, description=f"training Convex-NN-{args.model.upper()} (val loss {val_loss:.5f})"
            )
            log(f"epoch {epoch}: train loss {train_loss:.5f}, validation loss {val_loss:.5f}")

        model = train_model(
            ds,
            args.model,
            args.seed,
            max_epochs=args.epochs,
            patience=args.patience,
            time_budget_s=args.time_budget,
            hidden_u=args.hidden_u,
            hidden_z=args.hidden_z,
            layers=args.layers,
            on_epoch=on_epoch,
        )
    _save_model_pair(model, Path(args.out))
    _print_scores(
        model.meta["validation"],
        args.json,
        title=f"validation ({model.meta['epochs']} epochs, {model.meta['train_seconds']} s)",
    )
    log(f"wrote {args.out}")
    return 0


def _save_model_pair(model, out: Path) -> None:
    """The model and, for SQ, the numpy surrogate the planner reads (never torch), written as a pair
    or not at all (`staged_files`): on any failure the old pair stays."""
    from pyroswarm.outputs import staged_files

    finals = [out] + ([surrogate_path(out)] if model.kind == "sq" else [])
    try:
        with staged_files(*finals) as tmps:
            model.save(tmps[0])
            if model.kind == "sq":
                from pyroswarm.predict.export import ConvexSurrogate

                ConvexSurrogate.from_model(model).save(tmps[1])
    except OSError as exc:
        raise InputError(f"--out {out}: cannot write the model ({exc.strerror or exc})") from None


def cmd_evaluate(args: argparse.Namespace) -> int:
    _need_torch("evaluate")
    from pyroswarm.data.dataset import load_dataset
    from pyroswarm.predict.model import load_model
    from pyroswarm.predict.train import evaluate

    _torch_threads()
    model = load_model(args.model)
    if args.data:
        if args.instance or args.runs or args.grids:
            raise InputError("--data excludes --instance/--runs/--grids")
        ds = load_dataset(args.data)
    else:
        if not (args.instance and args.runs and args.grids):
            raise InputError("give --data FILE, or all of --instance, --runs and --grids")
        from pyroswarm.data.grids import grids_dataset
        from pyroswarm.fire import load_instance

        ds = grids_dataset(load_instance(args.instance), args.runs, args.grids, numbering=args.grid_numbering)
    _print_scores(evaluate(model, ds), args.json, title=f"Convex-NN-{model.kind.upper()} on {ds.n_pairs} pairs")
    return 0


def surrogate_path(model_path: str | Path) -> Path:
    """Where `train --model sq` writes the numpy surrogate: MODEL.pt -> MODEL.surrogate.npz."""
    p = Path(model_path)
    return p.with_name(p.name.removesuffix(".pt") + ".surrogate.npz")


def _torch_threads() -> None:
    import torch

    torch.set_num_threads(max(1, min(2, torch.get_num_threads())))


def _print_scores(scores: dict, as_json: bool, title: str) -> None:

    if as_json:
        from pyroswarm.jsonsafe import dumps

        print(dumps(scores))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("cells")
    table.add_column("predictor", no_wrap=True)
    for k in ("sensitivity", "specificity", "precision", "accuracy", "IoU new"):
        table.add_column(k[:4] + "." if k != "IoU new" else k, justify="right")
    for cells in ("all", "frontier"):
        for who, sc in (("model", scores[cells]), ("persistence", scores["persistence"][cells])):
            table.add_row(
                cells,
                who,
                *(
                    f"{sc[k]:.4f}" if k in sc else ""
                    for k in ("sensitivity", "specificity", "precision", "accuracy", "iou")
                ),
            )
    Console().print(table)
    if "burn_cost" in scores:
        bc = scores["burn_cost"]
        print(
            f"burn cost C_t+1: mean absolute error {bc['mean_abs_error']:.3f} cells "
            f"(mean true {bc['mean_true']:.2f}, mean error {bc['mean_error']:+.3f})"
        )
