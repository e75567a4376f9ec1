"""The slot commands of `pyroswarm`: `plan` (one slot: a scenario's first, a run's slot K, or a slot
file) and `instances` (every slot of an episode as data files and a SCIP model)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pyroswarm.errors import InputError
from pyroswarm.progress import log, progress_bar


def cmd_plan(args: argparse.Namespace) -> int:

    import numpy as np

    from pyroswarm.config import load_scenario, scenario_inputs
    from pyroswarm.mission.world import build_world, default_surrogate, ignite, slot_instance
    from pyroswarm.plan.planners import get_planner

    get_planner(args.planner)  # bad names fail before any work
    given = [k for k in ("scenario", "run", "instance") if getattr(args, k)]
    if len(given) != 1:
        raise InputError(
            "plan: give one of --scenario, --run (with --slot) or --instance, got "
            f"{', '.join('--' + k for k in given) or 'none'}"
        )
    if args.slot is not None and not args.run:
        raise InputError("--slot needs --run (a run folder whose episode holds the slot)")
    slot, where = 0, "first slot"
    if args.instance:
        import json

        from pyroswarm.plan.instance import SlotInstance

        inst = SlotInstance.load(args.instance)
        inst_meta = json.loads(Path(args.instance).read_text()).get("meta", {})
        scn_name, inputs = Path(args.instance).stem, [args.instance]
        where = f"slot file {args.instance}"
    elif args.run:
        from pyroswarm.mission.replay import replay_to_slot

        slot = 0 if args.slot is None else args.slot
        env, run_summary = replay_to_slot(args.run, slot)
        inst = env.obs.instance
        scn_name, inputs = env.scenario.general.name, [args.run]
        where = f"slot {slot} of the run in {args.run}"
    else:
        scn = load_scenario(args.scenario)
        scn_name, inputs = scn.general.name, scenario_inputs(scn)
    if args.out:  # checked and locked before the solve, so a long solve never ends in a refusal
        from pyroswarm.outputs import check_output_file

        check_output_file(args.out, inputs=inputs)
    if args.scenario:
        from pyroswarm.mission.env import future_seed

        # the scenario's seed unless --seed says otherwise, as `run` does: the same first slot as run's
        seed = scn.general.seed if args.seed is None else args.seed
        world = build_world(scn)
        state = ignite(world, seed)
        n = len(world.drone_base)
        inst = slot_instance(
            world, state, np.ones(n), np.ones(n, dtype=bool), default_surrogate(), seed=future_seed(seed, 0)
        )
    elif args.run:
        seed = int(run_summary["seed"]) + slot if args.seed is None else args.seed  # what run's planner had there
    else:
        seed = int(inst_meta.get("seed", 0)) + int(inst_meta.get("slot", 0)) if args.seed is None else args.seed
    from pyroswarm.errors import SolverError
    from pyroswarm.plan.checked import over_time_limit
    from pyroswarm.plan.planners import solve

    limit = args.time_limit or 30.0
    t0 = time.perf_counter()
    try:  # solve checks and re-scores the plan; its error is one line naming the planner
        res = solve(inst, args.planner, time_limit=limit, gap=args.gap, seed=seed)
    except SolverError as exc:  # ... and here the slot and scenario too, as run's do
        head = f"planner {args.planner!r}: "
        text = str(exc)
        if text.startswith(head):
            exc.args = (f"planner {args.planner!r}, slot {slot} of {scn_name}: {text[len(head) :]}",)
        raise
    wall = time.perf_counter() - t0
    late = over_time_limit(wall, limit)
    out = {**res.to_json(inst), "wall_s": wall, "over_time_limit": late}
    from pyroswarm.jsonsafe import dumps

    if args.out:
        from pyroswarm.outputs import staged_files

        path = Path(args.out)
        try:
            with staged_files(path) as (tmp,):
                tmp.write_text(dumps(out, indent=2) + "\n")
        except OSError as exc:
            raise InputError(f"--out {path}: cannot write ({exc.strerror})") from None
        log(f"wrote {path}")
    if args.json:
        print(dumps(out))
        return 0
    from rich.console import Console
    from rich.table import Table

    print(f"{scn_name}: {where}, {inst.n_cells} burning cells, planner {res.planner}")
    table = Table()
    for col in ("drone", "base", "cell", "order", "distance m"):
        table.add_column(col, justify="right")
    for srt, row in zip(res.sorties, out["sorties"], strict=True):
        table.add_row(
            str(row["drone"]),
            row["base"],
            str(row["cell"]),
            str(row["order"]),
            f"{inst.dist_m[srt.cell, srt.base]:.0f}",
        )
    Console().print(table)
    gap = "" if res.gap is None else f", gap {res.gap:.2%}"
    late = f" (over its time limit of {limit:g} s)" if late else ""
    print(
        f"status {res.status}{gap}; objective {res.objective:.3f} = burn {res.burn:.3f} + bases {res.base:.3f} "
        f"+ moves {res.move:.3f}; predicted burn C_t+1 {res.predicted_burn:.2f}; {res.runtime_s:.2f} s{late}"
        + (f"; {res.reason}" if res.reason else "")
    )
    return 0


def cmd_instances(args: argparse.Namespace) -> int:
    """Every slot of one episode as data: slot-NNN.json + .npz (`pyroswarm.plan.slotfile`) and
    slot-NNN.cip, the slot's MIP+CCRO model, planned and flown with --planner."""
    from pyroswarm.config import load_scenario, scenario_inputs, scenario_toml
    from pyroswarm.mission.env import MissionEnv
    from pyroswarm.outputs import staged_output
    from pyroswarm.plan.planners import get_planner, solve
    from pyroswarm.plan.scip import build_model

    get_planner(args.planner)  # bad names fail before any work
    if not args.time_limit > 0:
        raise InputError(f"--time-limit must be positive, got {args.time_limit}")
    scn = load_scenario(args.scenario)
    inputs = scenario_inputs(scn)
    env = MissionEnv(scn)
    seed = scn.general.seed if args.seed is None else args.seed
    obs, _ = env.reset(seed=seed)
    with staged_output(args.out, inputs=inputs, command="instances") as tmp, progress_bar() as prog:
        task = prog.add_task(f"instances {scn.general.name} / {args.planner}", total=scn.general.horizon_slots)
        (tmp / "scenario.toml").write_text(scenario_toml(scn, "the scenario of these slot files"))
        while not env.done:
            inst, k = obs.instance, obs.slot
            meta = {"scenario": scn.general.name, "slot": k, "seed": seed, "planner": args.planner}
            inst.save(tmp / f"slot-{k:03d}.json", meta)
            if inst.n_cells:
                build_model(inst).writeProblem(str(tmp / f"slot-{k:03d}.cip"), verbose=False)
            res = solve(inst, args.planner, time_limit=args.time_limit, gap=args.gap, seed=seed)
            obs, *_ = env.step(res)
            prog.update(task, advance=1, description=f"instances {scn.general.name}: slot {k}, {inst.n_cells} burning")
    log(f"wrote {env.slot} slots to {args.out} (slot-NNN.json, .npz, .cip; scenario.toml)")
    return 0
