"""The `pyroswarm` command: one subcommand per stage. Results go to stdout or files, logs to stderr.

Exit codes: 0 ok, 2 bad input (one-line error, no traceback) or stdout closed under the command, 3
solver failure, 130 interrupted (Ctrl-C, SIGTERM or SIGHUP; outputs left as they were).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from pyroswarm import __version__, process
from pyroswarm.cli_data import MAX_GRID_FILES, MAX_STATE_BYTES, cmd_dataset, cmd_evaluate, cmd_simulate, cmd_train
from pyroswarm.cli_slots import cmd_instances, cmd_plan  # the slot commands (plan, instances)
from pyroswarm.errors import InputError, PyroswarmError
from pyroswarm.progress import log, progress_bar

DEMO_SCENARIO = "forest20-a"


# -- run / demo -----------------------------------------------------------------------------------
def _episode(
    scenario: str, planner: str, seed, time_limit: float, gap: float, label: str, lookahead: str | None = None
):
    """One episode with a per-slot progress bar on stderr."""
    from pyroswarm.config import load_scenario, with_lookahead
    from pyroswarm.mission.env import MissionEnv
    from pyroswarm.mission.episode import run_episode
    from pyroswarm.plan.planners import get_planner

    get_planner(planner)  # bad names fail before any work
    if not time_limit > 0:
        raise InputError(f"--time-limit must be positive, got {time_limit}")
    scn = with_lookahead(load_scenario(scenario), lookahead)
    env = MissionEnv(scn)  # landscape, fleet and ignition errors surface before any progress output
    with progress_bar() as prog:
        task = prog.add_task(f"{label} {scn.general.name} / {planner}", total=scn.general.horizon_slots)

        def tick(o):
            line = (
                f"{label} {scn.general.name} / {planner}: slot {o.slot}, {o.burning} burning, {o.drops} drops, "
                f"{o.status}, {o.solve_time_s:.2f} s"
            )
            prog.update(task, advance=1, description=line)
            if not prog.console.is_terminal:
                log(line)  # no live bar when stderr is a file or a pipe: one line per slot instead

        return run_episode(env, planner, seed, time_limit=time_limit, gap=gap, on_slot=tick)


def _summary_table(eps, title: str):
    from rich import box
    from rich.table import Table

    table = Table(
        title=title,
        caption="moves in cells flown; solve s = the slowest slot's plan",
        box=box.SIMPLE_HEAD,
        padding=(0, 1),
        pad_edge=False,
        collapse_padding=True,
        show_edge=False,
    )
    for col in ("planner", "out", "rounds", "burned", "cost", "moves", "drops", "overrun", "swaps", "solve s"):
        table.add_column(col, justify="right", no_wrap=True)
    for e in eps:
        s = e.summary
        rounds = "-" if s["rounds"] is None else str(s["rounds"])
        table.add_row(
            s["planner"],
            "yes" if s["extinguished"] else "no",
            rounds,
            str(s["burned_cells"]),
            f"{s['burn_cost']:.1f}",
            f"{s['moves']:.1f}",
            str(s["drops"]),
            str(s["sorties_overrun"]),
            str(s["battery_swaps"]),
            f"{max(s['solve_time_s'], default=0.0):.2f}",
        )
    return table


def _about(path: Path) -> str:
    """A scenario file's first sentence of its leading comment (what the scenario is for)."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    cut = text.find(". ")
    return text if cut < 0 else text[: cut + 1]


def cmd_run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from pyroswarm.config import bundled_scenarios, load_scenario, scenario_inputs

    if args.list:
        from rich.table import Table

        table = Table(title="bundled scenarios (pyroswarm run --scenario NAME)")
        for col in ("name", "about", "landscape", "fire", "bases / drones", "slot, horizon"):
            table.add_column(col, no_wrap=col == "name", ratio=3 if col == "about" else None)
        for name, path in sorted(bundled_scenarios().items()):
            scn = load_scenario(name)
            lv, ig = scn.landscape, scn.ignition
            fire = f"cells {list(ig.cells)}" if ig.cells is not None else f"rc {[list(p) for p in ig.rc]}"
            table.add_row(
                name,
                _about(path),
                lv.instance or f"patchy {lv.rows}x{lv.cols}",
                f"{fire}, found after {scn.general.detection_delay_minutes:g} min",
                f"{len(scn.bases)} / {sum(b.drones for b in scn.bases)}",
                f"{scn.general.slot_minutes:g} min x {scn.general.horizon_slots}",
            )
        Console().print(table)
        return 0
    if args.scenario is None:
        raise InputError("give --scenario and --planner (or --list)")
    from pyroswarm.outputs import check_output_folder
    from pyroswarm.report.episode import write_run

    scn = load_scenario(args.scenario)
    if args.planner is None:  # a run folder's scenario.toml names the planner it was flown with
        if scn.general.planner is None:
            raise InputError(f"give --planner (the scenario {args.scenario} names none at its top level, key planner)")
        args.planner = scn.general.planner
    inputs = scenario_inputs(scn)
    label = args.planner.replace(":", "-").replace("/", "-")  # a module:function planner names no subfolder
    seed = scn.general.seed if args.seed is None else args.seed
    out = check_output_folder(
        f"runs/{scn.general.name}-{label}-{seed}" if args.out is None else args.out, inputs=inputs
    )  # before any work, the default folder too
    compare = _name_list("--compare", args.compare) or []
    from pyroswarm.plan.planners import get_planner

    for name in compare:  # bad names fail before any work
        get_planner(name)
    ep = _episode(args.scenario, args.planner, args.seed, args.time_limit, args.gap, "run", args.lookahead)
    others = tuple(
        _episode(args.scenario, name, args.seed, args.time_limit, args.gap, "compare", args.lookahead)
        for name in compare
    )
    write_run(out, ep, grids=args.grids, inputs=inputs, others=others)
    Console().print(_summary_table([ep], f"{ep.summary['scenario']}, seed {ep.summary['seed']}"))
    rasters = "".join(f", {n}" for n in ("fire.tif", "arrival.tif") if (out / n).exists())
    log(
        f"wrote {out}/summary.json, slots.csv, sorties.csv, scenario.toml, episode.geojson{rasters}, episode.gif, "
        "report.html"
    )
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The bundled default scenario with mip-ccro and the shipped predictor, against doing nothing."""
    from rich.console import Console

    from pyroswarm.config import load_scenario, scenario_inputs
    from pyroswarm.outputs import check_output_folder
    from pyroswarm.report.episode import write_run

    inputs = scenario_inputs(load_scenario(DEMO_SCENARIO))
    out = check_output_folder(args.out, inputs=inputs)
    t0 = time.perf_counter()
    ep = _episode(DEMO_SCENARIO, "mip-ccro", args.seed, 30.0, 1e-3, "demo")
    base = _episode(DEMO_SCENARIO, "none", args.seed, 30.0, 1e-3, "counterfactual")
    write_run(out, ep, inputs=inputs, base=base)
    s, b = ep.summary, base.summary
    Console().print(_summary_table([ep, base], f"{s['scenario']}, seed {s['seed']}: drones (mip-ccro) vs none"))
    saved = b["burned_cells"] - s["burned_cells"]
    print(
        f"mip-ccro: {s['burned_cells']} cells burned vs {b['burned_cells']} with no drones ({saved:+d} saved), "
        f"{s['moves']:.1f} cells flown; {time.perf_counter() - t0:.1f} s"
    )
    print(
        f"run folder: {out} (summary.json, slots.csv, sorties.csv, scenario.toml, episode.geojson, episode.gif, "
        "report.html)"
    )
    return 0


def _name_list(option: str, text: str | None) -> list[str] | None:
    """A comma-separated option as names (None when not given); an empty name is an error."""
    if text is None:
        return None
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise InputError(f"{option}: expected comma-separated names, got {text!r}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # a name given twice would double its episodes and count them as independent
        raise InputError(f"{option}: {', '.join(twice)} given more than once in {text!r}")
    return names


def cmd_bench(args: argparse.Namespace) -> int:
    from pyroswarm.config import load_scenario, scenario_inputs
    from pyroswarm.mission.bench import default_planners, run_bench

    names = _name_list("--scenarios", args.scenarios)
    planners = _name_list("--planners", args.planners)
    if planners is None:  # the default set, less what this installation cannot run, said on stderr
        planners, left = default_planners()
        for why in left:
            log(f"bench: left out of the default planners: {why}")
    last = args.seed + args.seeds - 1
    if last > SEED_MAX:
        raise InputError(
            f"--seed {args.seed} with --seeds {args.seeds} runs seeds up to {last}, past the largest seed {SEED_MAX}"
        )
    from pyroswarm.outputs import check_output_folder

    inputs = [p for n in names or () for p in scenario_inputs(load_scenario(n))]
    out = check_output_folder(args.out, inputs=inputs)
    md = run_bench(
        out,
        names,
        planners,
        args.seeds,
        seed0=args.seed,
        workers=args.workers,
        time_limit=args.time_limit,
        gap=args.gap,
        suite=args.suite,
        lookahead=args.lookahead,
        backend=args.backend,
        address=args.address,
    )
    print(md)
    log(f"wrote {out}/episodes.csv, summary.csv, table1.md and report.html")
    return 0


# -- parser ---------------------------------------------------------------------------------------
_PLANNER_HELP = (
    "mip, mip-ccro, benders, ga, greedy, greedy-threat, none, rollout, a planner an installed package "
    "declares (entry points 'pyroswarm.planners'), or your own function as package.module:function"
)


def _backend_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="where tasks run: a process pool here, or Ray (pip install 'pyroswarm[ray]'); the "
        "results are the same (default process)",
    )
    p.add_argument(
        "--address",
        metavar="auto|HOST:PORT",
        help="with --backend ray: join this Ray cluster (default: start a local Ray for the run)",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pyroswarm", description="Plan drone swarms that put out wildfires.")
    p.add_argument("--version", action="version", version=f"pyroswarm {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser(
        "simulate",
        help="simulate fire spread on a Cell2Fire instance",
        description="Simulate fire spread with pyroswarm's Cell2Fire-style engine and write "
        "Cell2Fire-style hourly grids DIR/Grids/GridsK/ForestGridHH.csv "
        "(HH = 00..H, 00 = the ignition; 1 = burning or burned).",
    )
    s.add_argument(
        "--instance",
        required=True,
        metavar="NAME_OR_DIR",
        help="bundled instance (Sub20x20, Sub40x40, 400cellsC1) or a Cell2Fire instance folder",
    )
    s.add_argument("--hours", type=int, required=True, metavar="H", help="fire periods (hours) to simulate")
    s.add_argument(
        "--ignition",
        type=int,
        metavar="CELL",
        help="1-based Cell2Fire cell id (default: the instance's Ignitions.csv, else random)",
    )
    s.add_argument(
        "--weather",
        metavar="FILE",
        help="weather CSV, relative to the instance folder or a path (default: Weather.csv)",
    )
    s.add_argument(
        "--runs", metavar="FILE.csv", help="batch: CSV with columns ignition,weather[,seed]; row K goes to Grids/GridsK"
    )
    s.add_argument("--seed", type=int, default=0, help="seed of random draws (ROS noise, default ignition)")
    s.add_argument(
        "--ros-cv",
        type=float,
        default=0.0,
        metavar="CV",
        help="Cell2Fire's ROS-CV: rates x (1 + CV |Z|), Z ~ N(0,1) per run (default 0)",
    )
    s.add_argument(
        "--fuel-system",
        choices=["fbp", "sb40"],
        default="fbp",
        help="fbp: the grid's codes go through fbp_lookup_table.csv to FBP fuel types; sb40: they are "
        "LANDFIRE FBFM40 codes (Scott & Burgan 40, Anderson 1-13), spread by Behave's Rothermel "
        "model (default fbp)",
    )
    s.add_argument(
        "--fuel-moisture",
        metavar="D?L?",
        help="sb40 only: a Scott & Burgan moisture scenario D1L1 .. D4L4 (default D2L2)",
    )
    s.add_argument(
        "--hold-weather",
        action="store_true",
        help="repeat the last weather row when the hours outlast the file (default: error)",
    )
    s.add_argument("--gif", action="store_true", help="also write DIR/Animations/AnimationK.gif")
    s.add_argument(
        "--grids",
        choices=["all", "final", "none"],
        default="all",
        help="all: every hourly grid; final: only each run's last grid file; none: no grids (with "
        "--burn-probability, the map alone) (default all)",
    )
    s.add_argument(
        "--burn-probability",
        action="store_true",
        help="also write DIR/BurnProbability.asc (.tif with rasterio) and .png: the share of the runs "
        "in which each cell burned, in [0, 1]",
    )
    s.add_argument(
        "--grid-numbering",
        choices=["hours", "cell2fire"],
        default="hours",
        help="hours: ForestGridHH is the state after HH hours; cell2fire: as the Cell2Fire binary numbers "
        "them, ForestGrid00 the ignition and NN the state after NN+1 periods, no file for 1 period "
        "(default hours)",
    )
    s.add_argument(
        "--final-grid",
        action="store_true",
        help="with --grid-numbering cell2fire: also write the final state in the file numbered one past "
        "the last hourly grid, as the Cell2Fire binary's --final-grid does (with hours numbering the "
        "last grid is the final state already)",
    )
    s.add_argument(
        "--no-limits",
        action="store_true",
        help=f"go past the limits of {MAX_GRID_FILES:,} grid files and {MAX_STATE_BYTES / 1e9:g} GB of cell states",
    )
    s.add_argument("--out", required=True, metavar="DIR", help="output folder")
    s.set_defaults(func=cmd_simulate)

    ds = sub.add_parser(
        "dataset",
        help="generate training pairs with the fire engine",
        description="Generate (Map_t, q_t) -> Map_t+1 pairs: environments of bundled and "
        "synthetic landscapes, random ignitions, hourly M0..M8, random quenching.",
    )
    ds.add_argument("--environments", type=int, default=75, help="environments (default 75, as the paper)")
    ds.add_argument("--fires", type=int, default=8, help="random ignitions per environment (default 8)")
    ds.add_argument(
        "--quench-variants",
        type=int,
        default=2,
        help="randomly quenched copies of each pair, for Convex-NN-SQ (default 2)",
    )
    ds.add_argument(
        "--quench",
        choices=["whole", "partial"],
        default="whole",
        help="whole: quenched cells get all their drops (q = 1), as the planner decides; partial: "
        "a random number of drops, q = drops / ceil(g) (default whole)",
    )
    ds.add_argument(
        "--kw-per-drop", type=float, default=4000.0, help="head fire intensity one drop puts out, kW/m (default 4000)"
    )
    ds.add_argument(
        "--fuel-system",
        choices=["fbp", "sb40"],
        default="fbp",
        help="fbp: bundled instances and synthetic FBP landscapes (the shipped data); sb40: synthetic "
        "Scott & Burgan landscapes under drawn moisture scenarios (default fbp)",
    )
    ds.add_argument("--workers", type=int, default=2, help="processes, or local Ray CPUs (default 2)")
    _backend_args(ds)
    ds.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    ds.add_argument("--out", required=True, metavar="FILE.npz", help="dataset file to write")
    ds.set_defaults(func=cmd_dataset)

    tr = sub.add_parser(
        "train",
        help="train Convex-NN-S or Convex-NN-SQ",
        description="Train an input-convex spread predictor on a dataset file.",
    )
    tr.add_argument("--model", required=True, choices=["s", "sq"], help="s: Convex-NN-S; sq: Convex-NN-SQ")
    tr.add_argument("--data", required=True, metavar="FILE", help="dataset file from `pyroswarm dataset`")
    tr.add_argument("--epochs", type=int, default=30, help="most epochs (default 30)")
    tr.add_argument("--patience", type=int, default=4, help="early-stopping patience in epochs (default 4)")
    tr.add_argument(
        "--time-budget",
        type=float,
        default=540.0,
        metavar="SECONDS",
        help="stop after the epoch that passes this (default 540)",
    )
    tr.add_argument("--hidden-u", type=int, default=32, help="channels of the feature path (default 32)")
    tr.add_argument(
        "--hidden-z",
        type=int,
        default=4,
        help="channels of the convex path (default 4; fewer make a smaller MIP epigraph)",
    )
    tr.add_argument("--layers", type=int, default=2, help="layers of the convex path (default 2)")
    tr.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    tr.add_argument("--json", action="store_true", help="print the validation scores as one JSON line")
    tr.add_argument("--out", required=True, metavar="MODEL", help="model file to write")
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser(
        "evaluate",
        help="score a predictor (Table 2 metrics)",
        description="Score a predictor on a dataset file, or on Cell2Fire-style grids.",
    )
    ev.add_argument(
        "--model", required=True, metavar="MODEL", help="s or sq for the shipped default models, or a model file"
    )
    ev.add_argument("--data", metavar="FILE", help="dataset file")
    ev.add_argument("--instance", metavar="NAME_OR_DIR", help="instance of the grids")
    ev.add_argument("--runs", metavar="RUNS.csv", help="runs CSV (ignition,weather) of the grids")
    ev.add_argument("--grids", metavar="DIR", help="folder holding Grids/GridsK/ForestGridHH.csv")
    ev.add_argument(
        "--grid-numbering",
        choices=["hours", "cell2fire"],
        default="hours",
        help="hours: ForestGridHH is the state after HH hours (pyroswarm simulate); cell2fire: the "
        "Cell2Fire binary's numbering, ForestGrid00 the ignition and NN the state after NN+1 "
        "periods (default hours)",
    )
    ev.add_argument("--json", action="store_true", help="print one JSON line")
    ev.add_argument(
        "--seed",
        type=int,
        default=0,
        help="no effect (scoring draws nothing at random); accepted as every command takes --seed",
    )
    ev.set_defaults(func=cmd_evaluate)

    pl = sub.add_parser(
        "plan",
        help="plan one slot: a scenario's first, a run's slot K, or a slot file",
        description="Build the first slot of a scenario (ignition, then the detection delay of "
        "free burn), or slot K of a run folder's episode (its recorded plans flown "
        "again up to K), or read a slot file of `pyroswarm instances`, and plan it "
        "with one planner.",
    )
    pl.add_argument("--scenario", metavar="FILE_OR_NAME", help="scenario TOML or bundled name: its first slot")
    pl.add_argument("--run", metavar="DIR", help="a run folder of `pyroswarm run`: its slot --slot")
    pl.add_argument("--slot", type=int, metavar="K", help="with --run: the slot to plan (default 0)")
    pl.add_argument("--instance", metavar="FILE.json", help="a slot file written by `pyroswarm instances`")
    pl.add_argument("--planner", required=True, metavar="NAME", help=_PLANNER_HELP)
    pl.add_argument("--time-limit", type=float, metavar="SECONDS", help="solver time limit (default 30)")
    pl.add_argument("--gap", type=float, default=1e-3, help="relative optimality gap to stop at (default 0.001)")
    pl.add_argument(
        "--seed", type=int, help="seed (default: the scenario's, as run uses; with --run, the one run's planner had)"
    )
    pl.add_argument("--json", action="store_true", help="print one JSON line")
    pl.add_argument("--out", metavar="FILE.json", help="also write the plan, as --json prints it, to this file")
    pl.set_defaults(func=cmd_plan)

    ins = sub.add_parser(
        "instances",
        help="write every slot of one episode as data files",
        description="Fly one episode with --planner and write each slot's instance as "
        'slot-NNN.json + slot-NNN.npz (docs/plan.md, "Slot instances as data") '
        "and slot-NNN.cip, the slot's MIP+CCRO model in SCIP's format.",
    )
    ins.add_argument("--scenario", required=True, metavar="FILE_OR_NAME", help="scenario TOML or bundled name")
    ins.add_argument("--planner", required=True, metavar="NAME", help=_PLANNER_HELP)
    ins.add_argument("--seed", type=int, help="episode seed (default: the scenario's seed)")
    ins.add_argument("--out", required=True, metavar="DIR", help="output folder")
    ins.add_argument("--time-limit", type=float, default=30.0, metavar="SECONDS", help="per-slot limit (default 30)")
    ins.add_argument("--gap", type=float, default=1e-3, help="relative optimality gap (default 0.001)")
    ins.set_defaults(func=cmd_instances)

    r = sub.add_parser(
        "run",
        help="run a closed-loop mission (slot by slot) and write its report",
        description="Ignite, let the fire burn for the detection delay, then plan, fly, quench and "
        "spread slot by slot until nothing burns or the horizon ends. Writes "
        "summary.json, slots.csv, sorties.csv, scenario.toml, episode.geojson, "
        "episode.gif and report.html into --out.",
    )
    r.add_argument("--scenario", metavar="FILE_OR_NAME", help="scenario TOML or bundled name (see --list)")
    r.add_argument(
        "--compare",
        metavar="A,B",
        help="also fly these planners on the same scenario and seed and show them beside it in report.html's headline",
    )
    r.add_argument("--planner", metavar="NAME", help=_PLANNER_HELP)
    r.add_argument(
        "--lookahead",
        choices=["mission", "slot"],
        help="override the scenario's objective.lookahead (slot: the paper's one-slot objective)",
    )
    r.add_argument("--seed", type=int, help="episode seed (default: the scenario's seed)")
    r.add_argument("--out", metavar="DIR", help="run folder (default runs/SCENARIO-PLANNER-SEED)")
    r.add_argument(
        "--time-limit", type=float, default=30.0, metavar="SECONDS", help="per-slot solver limit (default 30)"
    )
    r.add_argument("--gap", type=float, default=1e-3, help="relative optimality gap (default 0.001)")
    r.add_argument(
        "--grids",
        action="store_true",
        help="also write Grids/Grids1/ForestGridNN.csv, Cell2Fire-style: the fire at each slot's "
        "observation (NN = slot), then at the end",
    )
    r.add_argument("--list", action="store_true", help="list the bundled scenarios and stop")
    r.set_defaults(func=cmd_run)

    d = sub.add_parser(
        "demo",
        help="run the bundled demo mission",
        description=f"Run the default scenario ({DEMO_SCENARIO}) with mip-ccro and the shipped "
        "predictor, compare it with no drones, and write the run folder.",
    )
    d.add_argument("--seed", type=int, help="episode seed (default: the scenario's)")
    d.add_argument("--out", default="runs/demo", metavar="DIR", help="output folder (default runs/demo)")
    d.set_defaults(func=cmd_demo)

    bn = sub.add_parser(
        "bench",
        help="reproduce Table 1: scenarios x planners x seeds",
        description="Run every scenario with every planner over N seeds in a process pool or on "
        "Ray; write episodes.csv and table1.md (means with 95 % confidence intervals).",
    )
    bn.add_argument(
        "--scenarios",
        metavar="A,B",
        help="comma-separated scenario names or files (default forest20-a..d; none with --suite)",
    )
    bn.add_argument(
        "--suite",
        metavar="random:N[:SEED]",
        help="add N scenarios drawn at random from SEED (default 0): bundled and generated landscapes, "
        "fires, fleets and weights (docs/missions.md); values:N[:SEED] draws only scenarios with "
        "values at risk (communities); their files are written to OUT/suite/",
    )
    bn.add_argument(
        "--lookahead",
        choices=["mission", "slot"],
        help="override every scenario's objective.lookahead: slot = the paper's one-slot objective "
        "(default: as each scenario says)",
    )
    bn.add_argument(
        "--planners",
        metavar="A,B",
        help="comma-separated planners, as --planner of run (default mip,mip-ccro,ga,greedy,none, "
        "less any this installation lacks)",
    )
    bn.add_argument("--seeds", type=int, default=30, help="episodes per scenario and planner (default 30)")
    bn.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    bn.add_argument("--workers", type=int, default=None, help="processes, or local Ray CPUs (default: CPU count)")
    _backend_args(bn)
    bn.add_argument("--time-limit", type=float, default=30.0, metavar="SECONDS", help="per-slot solver limit")
    bn.add_argument("--gap", type=float, default=1e-3, help="relative optimality gap (default 0.001)")
    bn.add_argument("--out", default="runs/bench", metavar="DIR", help="output folder (default runs/bench)")
    bn.set_defaults(func=cmd_bench)
    return p


SEED_MAX = 2**32 - 1
MAX_HOURS = 10_000  # simulate --hours: 10,000 hourly grids per run is already more than anyone reads
# option -> (lowest, highest, whether the lowest itself is allowed): what every subcommand checks first
_BOUNDS = {
    "seed": (0, SEED_MAX, True),
    "time_limit": (0.0, 1e7, False),
    "gap": (0.0, 1.0, True),
    "hours": (0, MAX_HOURS, True),
    "ros_cv": (0.0, 10.0, True),
    "seeds": (1, 1_000_000, True),
    "workers": (1, 4096, True),
    "environments": (1, 1_000_000, True),
    "fires": (1, 10_000, True),
    "quench_variants": (0, 1000, True),
    "kw_per_drop": (0.0, 1e7, False),
    "epochs": (1, 100_000, True),
    "patience": (1, 100_000, True),
    "time_budget": (0.0, 1e7, False),
    "hidden_u": (1, 4096, True),
    "hidden_z": (1, 4096, True),
    "layers": (1, 64, True),
}


def check_numbers(args: argparse.Namespace) -> None:
    """Every numeric option within its range, finite, before any work: one InputError naming it."""
    import math

    for key, (lo, hi, lo_ok) in _BOUNDS.items():
        v = getattr(args, key, None)
        if v is None:
            continue
        flag = "--" + key.replace("_", "-")
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{flag} must be a finite number, got {v}")
        below = v < lo if lo_ok else v <= lo
        upper_open = key == "gap"  # a relative gap of 1 or more proves nothing
        above = v >= hi if upper_open else v > hi
        if below or above:

            def num(x) -> str:
                return str(x) if isinstance(x, int) else f"{x:g}"

            rng = (
                f"in [{num(lo)}, {num(hi)})"
                if upper_open
                else f"in {num(lo)}..{num(hi)}"
                if lo_ok
                else f"> {num(lo)} and at most {num(hi)}"
            )
            raise InputError(f"{flag} must be {rng}, got {num(v)}")


def main(argv: list[str] | None = None) -> int:
    """The `pyroswarm` command: its exit code. 130 after Ctrl-C, SIGTERM or SIGHUP, at any moment once
    Python runs this: the clean-up comes first (staged outputs dropped, locks released, worker
    processes ended), so an output folder holds its earlier content or none. 2 when stdout is closed
    under it (`pyroswarm run ... | head -0`): "pyroswarm: stdout closed" on stderr, files written kept."""
    old: dict = {}
    try:
        # First of all: a signal from here on is an interrupt with its clean-up, not a sudden death. A
        # signal already ignored stays so (nohup's SIGHUP).
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            process.signalled.clear()
            for name in process.SIGNALS:
                sig = getattr(signal, name, None)  # Windows has no SIGHUP
                if sig is not None and process.ours_to_take(signal.getsignal(sig)):
                    old[sig] = signal.signal(sig, process.terminated)
        process.any_encoding()
        code = _main(argv)
        sys.stdout.flush()  # a closed stdout shows here, not in Python's flush at exit
    except KeyboardInterrupt:  # before the command started, or after it ended
        process.ending(argv)
        process.say("pyroswarm: interrupted")
        code = 130
    except BrokenPipeError:
        process.ending(argv)
        code = process.stdout_closed()
    except SystemExit as exc:  # rich's Console exits 1 on a broken pipe, silently
        process.ending(argv)
        if not isinstance(exc.__context__, BrokenPipeError):
            raise
        code = process.stdout_closed()
    finally:
        process.ending(argv)
        _release_outputs()
        if argv is not None:
            import signal

            for sig, handler in old.items():
                signal.signal(sig, handler)
    if code == 130 and argv is None:
        # CPython marks a KeyboardInterrupt that passed through exec() or eval() of a string (numpy's,
        # re's and dataclasses' imports run such code) as unhandled even when it was caught, and then
        # ends the process by SIGINT at exit: status -2 to a parent, not 130. The clean-up is done by
        # now (staged outputs dropped, locks released, pools and Ray stopped), so exit 130 directly.
        import os

        process.flush_quietly()
        os._exit(130)
    return code


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        check_numbers(args)
        return args.func(args)
    except PyroswarmError as exc:
        process.say(f"pyroswarm {args.command}: error: {exc}")
        return exc.exit_code
    except KeyboardInterrupt:
        process.say("pyroswarm: interrupted")
        return 130
    except ImportError as exc:
        # Ctrl-C while an extension module initializes (highspy's, SCIP's) comes out as an ImportError
        # caused by the KeyboardInterrupt: it is the interrupt all the same
        if not process.caused_by_interrupt(exc):
            raise
        process.say("pyroswarm: interrupted")
        return 130
    except MemoryError:
        process.say(f"pyroswarm {args.command}: error: out of memory (a smaller landscape, fewer runs or fewer hours)")
        return 2
    except OSError as exc:  # disk full, a folder made read-only mid-run: staged outputs were not swapped in
        if isinstance(exc, BrokenPipeError) and process.stdout_broken():
            return process.stdout_closed()
        if process.caused_by_interrupt(exc):  # raised by the interrupt's clean-up (a hung-up terminal's EIO)
            process.say("pyroswarm: interrupted")
            return 130
        where = f": {exc.filename}" if exc.filename else ""
        process.say(f"pyroswarm {args.command}: error: {exc.strerror or exc}{where} (earlier outputs are as they were)")
        return 2
    finally:
        _release_outputs()


def _release_outputs() -> None:
    """Drop the output locks this process holds (none if pyroswarm.outputs was never loaded)."""
    outputs = sys.modules.get("pyroswarm.outputs")
    if outputs is not None:
        outputs.release_outputs()


if __name__ == "__main__":
    sys.exit(main())
