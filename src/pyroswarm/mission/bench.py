"""`pyroswarm bench`: the paper's Table 1 -- scenarios x planners x seeds in a process pool.

Writes `episodes.csv` (one row per episode) and `table1.md` (means with 95 % confidence intervals).
Intervals: Student t for means (the t quantiles below are the standard two-sided 97.5 % table values,
e.g. Abramowitz and Stegun 26.10, with the normal 1.96 past 30 degrees of freedom), Wilson for the
share of episodes extinguished (containment).
"""

from __future__ import annotations

import csv
import io
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from pyroswarm.progress import progress_bar

TABLE1_SCENARIOS = ("forest20-a", "forest20-b", "forest20-c", "forest20-d")
TABLE1_PLANNERS = ("mip", "mip-ccro", "ga", "greedy", "none")
COLUMNS = ("scenario", "planner", "seed", "extinguished", "rounds", "burned_cells", "burn_cost", "moves", "moves_m",
           "drops", "sorties_overrun", "battery_swaps", "solve_time_total_s", "solve_time_max_s", "slots")

# t_{0.975, df} for df = 1..30; beyond 30 the normal 1.96 is within 2 %.
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
         2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(df: int) -> float:
    return _T975[df - 1] if 1 <= df <= 30 else 1.96


def mean_ci(values) -> tuple[float, float] | None:
    """(mean, half-width of the 95 % t interval); half-width 0 for a single value; None if empty."""
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if v.size == 0:
        return None
    if v.size == 1:
        return float(v[0]), 0.0
    return float(v.mean()), t975(v.size - 1) * float(v.std(ddof=1)) / math.sqrt(v.size)


def wilson(k: int, n: int) -> tuple[float, float, float]:
    """(share, low, high): the Wilson score interval at 95 % for k successes in n."""
    z = 1.96
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, max(0.0, centre - half), min(1.0, centre + half)


def _one(task: tuple[str, str, int, float, float]) -> dict:
    from pyroswarm.mission.episode import run_episode

    scenario, planner, seed, time_limit, gap = task
    s = run_episode(scenario, planner, seed, time_limit=time_limit, gap=gap).summary
    row = {k: s[k] for k in COLUMNS if k in s}
    row["solve_time_total_s"] = float(sum(s["solve_time_s"]))
    row["solve_time_max_s"] = float(max(s["solve_time_s"], default=0.0))
    row["scenario_arg"] = scenario
    return row


def _fmt(ci, digits=1) -> str:
    if ci is None:
        return "–"
    m, h = ci
    return f"{m:.{digits}f} ± {h:.{digits}f}"


def table_markdown(rows: list[dict], scenarios: list[str], planners: list[str], seeds: int, command: str) -> str:
    out = [f"Produced by `{command}` ({seeds} seeds per cell; mean ± 95 % CI half-width; rounds over the "
           "extinguished episodes only; containment = share of episodes extinguished within the horizon, "
           "Wilson 95 % interval).", ""]
    out.append("| scenario | planner | moves (cells) | rounds | burn cost | solve time / slot (s) | containment |")
    out.append("|---|---|---|---|---|---|---|")
    for scn in scenarios:
        for pl in planners:
            rs = [r for r in rows if r["scenario_arg"] == scn and r["planner"] == pl]
            if not rs:
                continue
            k = sum(1 for r in rs if r["extinguished"])
            share, lo, hi = wilson(k, len(rs))
            per_slot = [r["solve_time_total_s"] / max(r["slots"], 1) for r in rs]
            out.append(f"| {rs[0]['scenario']} | {pl} | {_fmt(mean_ci(r['moves'] for r in rs))} | "
                       f"{_fmt(mean_ci(r['rounds'] for r in rs), 2)} | {_fmt(mean_ci(r['burn_cost'] for r in rs))} | "
                       f"{_fmt(mean_ci(per_slot), 3)} | {share:.0%} ({lo:.0%}–{hi:.0%}) |")
    return "\n".join(out) + "\n"


def run_bench(out: Path, scenarios: list[str] | None, planners: list[str], seeds: int, *, seed0: int = 0,
              workers: int | None = None, time_limit: float = 30.0, gap: float = 1e-3) -> str:
    from pyroswarm.config import load_scenario
    from pyroswarm.fire.io import staged_output
    from pyroswarm.plan.planners import get_planner

    scenarios = list(scenarios or TABLE1_SCENARIOS)
    for p in planners:
        get_planner(p)
    for s in scenarios:
        load_scenario(s)  # bad files fail before the pool starts
    tasks = [(s, p, seed0 + k, time_limit, gap) for s in scenarios for p in planners for k in range(seeds)]
    workers = workers or os.cpu_count() or 1
    rows: list[dict | None] = [None] * len(tasks)  # in task order, whatever order the pool finishes in
    t0 = time.perf_counter()
    with progress_bar() as prog:
        bar = prog.add_task("bench episodes", total=len(tasks))
        step = max(1, len(tasks) // 10)
        finished = 0

        def done(k: int, row: dict) -> None:
            nonlocal finished
            rows[k] = row
            finished += 1
            prog.update(bar, advance=1)
            if not prog.console.is_terminal and (finished % step == 0 or finished == len(tasks)):
                # no live bar in a pipe
                print(f"bench: {finished}/{len(tasks)} episodes, {time.perf_counter() - t0:.0f} s", file=sys.stderr)

        if workers == 1:
            for k, t in enumerate(tasks):
                done(k, _one(t))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futs = {pool.submit(_one, t): k for k, t in enumerate(tasks)}
                for f in as_completed(futs):
                    done(futs[f], f.result())
    command = (f"pyroswarm bench --scenarios {','.join(scenarios)} --planners {','.join(planners)} --seeds {seeds}"
               f"{'' if seed0 == 0 else f' --seed {seed0}'}")
    md = table_markdown(rows, scenarios, planners, seeds, command)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})
    with staged_output(Path(out)) as tmp:
        (tmp / "episodes.csv").write_text(buf.getvalue())
        (tmp / "table1.md").write_text(md)
    return md
