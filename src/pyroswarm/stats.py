"""The statistics behind every bench table and report: t intervals of means, Wilson intervals of
shares, and the per-(scenario, planner) groups of episode rows they are taken over. `mission.bench`
(the runs and the Markdown tables) and `report.bench` (the HTML report) both read them from here."""

from __future__ import annotations

import math

import numpy as np

# t_{0.975, df} for df = 1..30; beyond 30 the normal 1.96 is within 2 %.
_T975 = (
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
)


def t975(df: int) -> float:
    return _T975[df - 1] if 1 <= df <= 30 else 1.96


def mean_ci(values) -> tuple[float, float | None] | None:
    """(mean, half-width of the 95 % t interval); half-width None for a single value (no interval);
    None if empty."""
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if v.size == 0:
        return None
    if v.size == 1:
        return float(v[0]), None
    return float(v.mean()), t975(v.size - 1) * float(v.std(ddof=1)) / math.sqrt(v.size)


def wilson(k: int, n: int) -> tuple[float, float, float]:
    """(share, low, high): the Wilson score interval at 95 % for k successes in n."""
    z = 1.96
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # clipped so the share always lies inside its interval: rounding leaves 6/6's high bound 1e-16 below 1
    return p, min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def ran(rows: list[dict]) -> list[dict]:
    """The rows of episodes that ran to their end (not `failed`): what every table's figures are over."""
    return [r for r in rows if not r.get("failed")]


def n_failed(rows: list[dict], planner: str, scenario: str | None = None) -> int:
    """How many of a planner's episodes failed (on one scenario as given, or on all)."""
    return sum(
        1
        for r in rows
        if r.get("failed") and r["planner"] == planner and (scenario is None or r["scenario_arg"] == scenario)
    )


def groups(rows: list[dict], scenarios: list[str], planners: list[str]):
    """For every (scenario, planner) that ran, in that order: (scenario as given, planner, its episode rows,
    (episodes extinguished, share, Wilson low, high), planner seconds per slot of each episode). Failed
    episodes are left out (`ran`)."""
    rows = ran(rows)
    for scn in scenarios:
        for pl in planners:
            rs = [r for r in rows if r["scenario_arg"] == scn and r["planner"] == pl]
            if rs:
                k = sum(1 for r in rs if r["extinguished"])
                yield scn, pl, rs, (k, *wilson(k, len(rs))), [r["solve_time_total_s"] / max(r["slots"], 1) for r in rs]
