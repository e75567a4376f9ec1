"""Ablation of mip-ccro's value of the future (pyroswarm.mission.future): every rule of `slot_future`
switched off one at a time, by patching the module in this process, against the full stack and the
unpatched greedy and rollout planners, judged by mission cost.

    .venv/bin/python benchmarks/future_ablation.py --suite random:16:4401 --seeds 2
    .venv/bin/python benchmarks/future_ablation.py --suite values:16:4402 --seeds 2 --variants full,c,nocheck,cn,greedy

Variants (letters as in --variants) of the stack as it is now:

    full     the stack as shipped
    b        no CONTAIN_SLOTS rule: a fire is never "winning"
    c        no fight_pays / fought value: d wherever the fire is not winning
    e        no holdover floor (holdover 0)
    f        the holdover floor counted once where winning (not x slots_left)
    g        candidate: d alone everywhere, the holdover floor x slots_left
    h        candidate: d alone everywhere, the holdover floor once
    nocheck  the full stack with mip-ccro's engine check of its plan off (objective.check_samples = 0)
    bn, cn, en, fn   b, c, e, f with the engine check off: against nocheck
    greedy   the greedy planner (unpatched; its plans read no future)
    rollout  the rollout planner (unpatched)

The u blend and the WINNABLE override (variants a, d and the candidates i, j, k of the first
tables) were removed after this ablation; the script of commit af53bfc ran them on the module before.

Episodes run in one process, one at a time; every finished episode is appended to --out's
episodes.csv, and a rerun with the same --out skips the episodes already there.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pyroswarm.mission.future as fut

ORIGINAL = fut.slot_future


def _ablated(*, contain: bool = True, fight: bool = True, holdover_x_slots: bool = True, always_winning: bool = False):
    """A slot_future with the named rules switched off; with every flag at its default it is
    fut.slot_future written out (the constants are read from the module, so they can be patched too)."""

    def slot_future(sim, state, value, slots_left, inst, base_rc, kw_per_drop, *, samples=4, seed=0, holdover=0.0):
        if inst.n_cells == 0 or slots_left <= 0:
            return np.zeros(inst.n_cells)
        from pyroswarm.plan.feasibility import greedy_pairs

        drops = len(greedy_pairs(inst))
        rho = min(1.0, drops / float(inst.drops_needed.sum()))
        won_holdover = holdover * slots_left if holdover_x_slots else holdover
        if always_winning or (contain and fut.CONTAIN_SLOTS * rho >= 1.0):
            return fut.future_damage(sim, state, value, slots_left, samples=samples, seed=seed, holdover=won_holdover)
        d = fut.future_damage(sim, state, value, slots_left, samples=samples, seed=seed, holdover=holdover)
        if not fight:
            return d
        fleet = fut.FleetModel.for_slot(sim, inst, base_rc, kw_per_drop, drops)
        if fut.fight_pays(sim, state, value, slots_left, fleet, inst.weights, samples=samples, seed=seed)[0]:
            return d
        fought = fut.fought_damage(sim, state, value, slots_left, fleet, samples=samples, seed=seed)
        return fut.with_holdover(np.minimum(fought, d), state, value, holdover)

    return slot_future


def _no_holdover(inner):
    def slot_future(*args, holdover=0.0, **kw):
        return inner(*args, holdover=0.0, **kw)

    return slot_future


NO_CHECK = {"check_samples": 0}
# name -> (planner, description, attributes of pyroswarm.mission.future to set for the run[, objective keys])
VARIANTS: dict[str, tuple] = {
    "full": ("mip-ccro", "the full stack", {}),
    "b": ("mip-ccro", "no CONTAIN_SLOTS rule (never winning)", {"CONTAIN_SLOTS": 0}),
    "c": ("mip-ccro", "no fight_pays / fought value (d)", {"slot_future": _ablated(fight=False)}),
    "e": ("mip-ccro", "no holdover floor", {"slot_future": _no_holdover(ORIGINAL)}),
    "f": ("mip-ccro", "holdover once where winning", {"slot_future": _ablated(holdover_x_slots=False)}),
    "g": ("mip-ccro", "candidate: d + floor x slots_left", {"slot_future": _ablated(always_winning=True)}),
    "h": (
        "mip-ccro",
        "candidate: d + floor once",
        {"slot_future": _ablated(always_winning=True, holdover_x_slots=False)},
    ),
    "nocheck": ("mip-ccro", "full stack, no engine check of the plan", {}, NO_CHECK),
    "bn": ("mip-ccro", "b, no engine check", {"CONTAIN_SLOTS": 0}, NO_CHECK),
    "cn": ("mip-ccro", "c, no engine check", {"slot_future": _ablated(fight=False)}, NO_CHECK),
    "en": ("mip-ccro", "e, no engine check", {"slot_future": _no_holdover(ORIGINAL)}, NO_CHECK),
    "fn": ("mip-ccro", "f, no engine check", {"slot_future": _ablated(holdover_x_slots=False)}, NO_CHECK),
    "greedy": ("greedy", "greedy (reference)", {}),
    "rollout": ("rollout", "rollout (reference)", {}),
}
FIELDS = ("variant", "scenario", "seed", "mission_cost", "extinguished", "burn_cost", "moves", "wall_time_s")


@contextlib.contextmanager
def patched(attrs: dict):
    """Set the attributes of pyroswarm.mission.future for the block; the originals come back after."""
    saved = {k: getattr(fut, k) for k in attrs}
    try:
        for k, v in attrs.items():
            setattr(fut, k, v)
        yield
    finally:
        for k, v in saved.items():
            setattr(fut, k, v)


def run(paths: list[Path], variants: list[str], seeds: int, out_csv: Path, time_limit: float) -> list[dict]:
    from pyroswarm.mission.episode import run_episode

    rows = read_rows(out_csv)
    done = {(r["variant"], r["scenario"], r["seed"]) for r in rows}
    new = not out_csv.exists()
    with out_csv.open("a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        if new:
            w.writeheader()
        for p in paths:  # scenario by scenario, so that a stopped run leaves every variant on the same scenarios
            for seed in range(seeds):
                for v in variants:
                    if (v, p.stem, seed) in done:
                        continue
                    planner, _, attrs, *objective = VARIANTS[v]
                    t0 = time.perf_counter()
                    with patched(attrs):
                        s = run_episode(scenario_of(p, *objective), planner, seed, time_limit=time_limit).summary
                    row = {
                        "variant": v,
                        "scenario": p.stem,
                        "seed": seed,
                        "mission_cost": float(s["mission_cost"]),
                        "extinguished": bool(s["extinguished"]),
                        "burn_cost": float(s["burn_cost"]),
                        "moves": float(s["moves"]),
                        "wall_time_s": time.perf_counter() - t0,
                    }
                    w.writerow(row)
                    fh.flush()
                    rows.append(row)
                    print(
                        f"{p.stem} seed {seed} {v:8s} cost {row['mission_cost']:12.1f} "
                        f"out {row['extinguished']!s:5s} {row['wall_time_s']:6.1f} s",
                        file=sys.stderr,
                        flush=True,
                    )
    return rows


def scenario_of(path: Path, objective: dict | None = None):
    """The scenario file, or the loaded scenario with these [objective] keys replaced."""
    if not objective:
        return path
    from dataclasses import replace

    from pyroswarm.config import load_scenario

    scn = load_scenario(path)
    return replace(scn, objective=replace(scn.objective, **objective))


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return [
            {
                **r,
                "seed": int(r["seed"]),
                "mission_cost": float(r["mission_cost"]),
                "extinguished": r["extinguished"] == "True",
            }
            for r in csv.DictReader(fh)
        ]


def table(rows: list[dict], variants: list[str]) -> str:
    """Markdown: per variant, total mission cost over the episodes every variant finished, its ratio to
    the full stack, greedy and rollout, scenarios worse / better than full by > 1 %, containment."""
    by: dict[str, dict[tuple[str, int], dict]] = {}
    for r in rows:
        by.setdefault(r["variant"], {})[(r["scenario"], r["seed"])] = r
    present = [v for v in variants if v in by]
    common = set.intersection(*(set(by[v]) for v in present)) if present else set()
    scen = sorted({s for s, _ in common})
    total = {v: sum(by[v][k]["mission_cost"] for k in common) for v in present}

    def ratio(v, ref):
        return f"{total[v] / total[ref]:.3f}" if ref in total and total[ref] > 0 else "-"

    def per_scenario(v):
        return {s: sum(by[v][k]["mission_cost"] for k in common if k[0] == s) for s in scen}

    ref = per_scenario("full") if "full" in present else None
    out = [
        f"{len(scen)} scenarios, {len(common)} episodes per variant.",
        "",
        "| variant | what | total mission cost | / full | / greedy | / rollout | scenarios worse > 1 % | "
        "better > 1 % | extinguished |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for v in present:
        if ref is not None and v != "full":
            mine = per_scenario(v)
            worse = sum(mine[s] > 1.01 * ref[s] for s in scen)
            better = sum(mine[s] < 0.99 * ref[s] for s in scen)
            wb = f"{worse} | {better}"
        else:
            wb = "- | -"
        ext = sum(by[v][k]["extinguished"] for k in common)
        out.append(
            f"| {v} | {VARIANTS[v][1]} | {total[v]:,.0f} | {ratio(v, 'full')} | {ratio(v, 'greedy')} | "
            f"{ratio(v, 'rollout')} | {wb} | {ext}/{len(common)} |"
        )
    return "\n".join(out)


def write_cases(spec: str, out: Path) -> list[Path]:
    from pyroswarm.mission.suite import draw_scenario

    folder = out / "scenarios"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for item in spec.split(","):
        seed, k = (int(x) for x in item.split(":"))
        s = draw_scenario(seed, k)
        paths.append(folder / f"{s.name}.toml")
        paths[-1].write_text(s.toml)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="random:16:4401", help="random:N:SEED or values:N:SEED")
    ap.add_argument(
        "--cases",
        default=None,
        help="instead of --suite, single suite scenarios SEED:K,... "
        "(draw_scenario(SEED, K) of the random kind), e.g. the failures the rules were added for",
    )
    ap.add_argument("--seeds", type=int, default=2, help="episode seeds 0..K-1 per scenario")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated, of: " + ",".join(VARIANTS))
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per slot (run_episode's default)")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for the scenario files and episodes.csv (default: a temporary one); an existing one resumes",
    )
    ap.add_argument("--table-only", action="store_true", help="print the table of --out's episodes, run nothing")
    a = ap.parse_args(argv)
    variants = [v.strip() for v in a.variants.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        ap.error(f"unknown variants {bad}; known: {','.join(VARIANTS)}")
    from pyroswarm.mission.suite import parse_suite, write_suite

    n, sseed, kind = parse_suite(a.suite, kinds=True)
    with contextlib.ExitStack() as stack:
        out = a.out or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        out.mkdir(parents=True, exist_ok=True)
        csv_path = out / "episodes.csv"
        if a.table_only:
            rows = read_rows(csv_path)
        else:
            paths = write_suite(n, sseed, out / "scenarios", kind) if not a.cases else write_cases(a.cases, out)
            rows = run(paths, variants, a.seeds, csv_path, a.time_limit)
        print(f"`{a.cases or a.suite}`, seeds 0..{a.seeds - 1}\n")
        print(table(rows, variants))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
