"""The `pyroswarm` command: one subcommand per stage. Results go to stdout or files, logs to stderr.

Exit codes: 0 ok, 2 bad input (one-line error, no traceback), 3 solver failure.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from pyroswarm import __version__
from pyroswarm.errors import InputError, PyroswarmError


def _progress():
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=Console(stderr=True), transient=True)


def _log(msg: str) -> None:
    print(msg, file=sys.stderr)


# -- simulate -------------------------------------------------------------------------------------
def cmd_simulate(args: argparse.Namespace) -> int:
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
    if args.runs and args.ignition is not None:
        raise InputError("--ignition and --runs exclude each other (give ignitions in the runs file)")
    settings = EngineSettings(ros_cv=args.ros_cv)
    landscape = load_instance(args.instance)
    if args.runs:
        specs = read_runs_csv(args.runs, landscape, args.seed)
    else:
        ign = args.ignition
        if ign is None:
            ign = default_ignition(landscape, np.random.default_rng(args.seed))
        else:
            landscape.check_ignition(ign, where="--ignition")
        specs = [RunSpec(ign, None, args.seed)]
    weathers = load_weathers(landscape, specs, args.weather, args.hold_weather)
    t0 = time.perf_counter()
    with _progress() as bar:
        task = bar.add_task(f"simulating {len(specs)} fire(s) on {landscape.name}",
                            total=args.hours * ((len(specs) + 511) // 512))
        states = simulate_runs(landscape, specs, weathers, args.hours, settings,
                               on_period=lambda t: bar.advance(task))
    sim_s = time.perf_counter() - t0
    out = Path(args.out)
    config = {
        "command": "simulate", "pyroswarm": __version__, "instance": str(args.instance), "hours": args.hours,
        "ros_cv": args.ros_cv, "hold_weather": args.hold_weather, "weather_override": args.weather,
        "runs": specs_config(specs),
    }
    with _progress() as bar:
        task = bar.add_task("writing grids", total=len(specs))
        write_run_outputs(out, states, config, args.gif, on_run=lambda k: bar.advance(task))
    burned = ((states[:, -1] == 1) | (states[:, -1] == 2) | (states[:, -1] == 3)).reshape(len(specs), -1).sum(1)
    _log(f"simulated {len(specs)} fire(s) x {args.hours} h in {sim_s:.2f} s; wrote {out / 'Grids'}")
    for k, (s, b) in enumerate(zip(specs, burned, strict=True)):
        if k < 10 or k == len(specs) - 1:
            print(f"run {k + 1}: ignition {s.ignition}, weather {s.weather or args.weather or 'Weather.csv'}, "
                  f"burned {int(b)} cells after {args.hours} h")
        elif k == 10:
            print("...")
    return 0


# -- demo -----------------------------------------------------------------------------------------
def cmd_demo(args: argparse.Namespace) -> int:
    """For now the fire demo: one 8-hour Sub40x40 fire, hourly table, grids and an animation."""
    from rich.console import Console
    from rich.table import Table

    from pyroswarm.fire import EngineSettings, load_instance
    from pyroswarm.fire.engine import BURNED, BURNING
    from pyroswarm.fire.runs import RunSpec, load_weathers, simulate_runs, write_run_outputs

    landscape = load_instance("Sub40x40")
    specs = [RunSpec(1065, "Weathers/Weather204.csv", args.seed)]
    weathers = load_weathers(landscape, specs, None, False)
    hours = 8
    t0 = time.perf_counter()
    states = simulate_runs(landscape, specs, weathers, hours, EngineSettings())
    sim_s = time.perf_counter() - t0
    out = Path(args.out)
    write_run_outputs(out, states, {"command": "demo", "runs": [vars(s) for s in specs], "hours": hours},
                      gif=True)
    table = Table(title=f"Sub40x40, ignition 1065, Weathers/Weather204.csv ({sim_s:.2f} s)")
    for col in ("hour", "burning", "burned out", "burned total"):
        table.add_column(col, justify="right")
    for t in range(hours + 1):
        s = states[0, t]
        nb, no = int((s == BURNING).sum()), int((s == BURNED).sum())
        table.add_row(str(t), str(nb), str(no), str(nb + no))
    Console().print(table)
    print(f"grids: {out / 'Grids' / 'Grids1'}  animation: {out / 'Animations' / 'Animation1.gif'}")
    return 0


# -- parser ---------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pyroswarm", description="Plan drone swarms that put out wildfires.")
    p.add_argument("--version", action="version", version=f"pyroswarm {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("simulate", help="simulate fire spread on a Cell2Fire instance",
                       description="Simulate fire spread with pyroswarm's Cell2Fire-style engine and write "
                                   "Cell2Fire-style hourly grids DIR/Grids/GridsK/ForestGridHH.csv "
                                   "(HH = 00..H, 00 = the ignition; 1 = burning or burned).")
    s.add_argument("--instance", required=True, metavar="NAME_OR_DIR",
                   help="bundled instance (Sub20x20, Sub40x40, 400cellsC1) or a Cell2Fire instance folder")
    s.add_argument("--hours", type=int, required=True, metavar="H", help="fire periods (hours) to simulate")
    s.add_argument("--ignition", type=int, metavar="CELL",
                   help="1-based Cell2Fire cell id (default: the instance's Ignitions.csv, else random)")
    s.add_argument("--weather", metavar="FILE",
                   help="weather CSV, relative to the instance folder or a path (default: Weather.csv)")
    s.add_argument("--runs", metavar="FILE.csv",
                   help="batch: CSV with columns ignition,weather[,seed]; row K goes to Grids/GridsK")
    s.add_argument("--seed", type=int, default=0, help="seed of random draws (ROS noise, default ignition)")
    s.add_argument("--ros-cv", type=float, default=0.0, metavar="CV",
                   help="Cell2Fire's ROS-CV: rates x (1 + CV |Z|), Z ~ N(0,1) per run (default 0)")
    s.add_argument("--hold-weather", action="store_true",
                   help="repeat the last weather row when the hours outlast the file (default: error)")
    s.add_argument("--gif", action="store_true", help="also write DIR/Animations/AnimationK.gif")
    s.add_argument("--out", required=True, metavar="DIR", help="output folder")
    s.set_defaults(func=cmd_simulate)

    d = sub.add_parser("demo", help="run the bundled demo",
                       description="Run the bundled demo (for now: an 8-hour fire on Sub40x40).")
    d.add_argument("--seed", type=int, default=0, help="seed")
    d.add_argument("--out", default="runs/demo", metavar="DIR", help="output folder (default runs/demo)")
    d.set_defaults(func=cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except PyroswarmError as exc:
        print(f"pyroswarm {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("pyroswarm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
