"""The bench's report.html: the planners compared per scenario, with 95 % intervals (matplotlib charts
inline, self-contained), beside table1.md and summary.csv."""

from __future__ import annotations

import html

import numpy as np

from pyroswarm.report.charts import pyplot, to_svg

METRICS = (("burn_cost", "burn cost (value of cells burned)"), ("moves", "distance flown (cells)"),
           ("mission_cost", "mission cost (the scenario's weights)"),
           ("solve_time_per_slot_s", "planner seconds per slot"))


def _grouped(scenarios: list[str], planners: list[str], values: dict, ylabel: str, interval: str) -> str:
    """Bars per scenario, one per planner, with error bars (none where there is no interval)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(scenarios) * max(1, len(planners)) / 2), 3.0))
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(scenarios))
    for k, pl in enumerate(planners):
        got = [values.get((s, pl), (np.nan, None, None)) for s in scenarios]
        mean = [m for m, _, _ in got]
        # no bar where there is no interval (one value): a zero-length one
        err = np.array([[0.0 if lo is None else m - lo for m, lo, _ in got],
                        [0.0 if hi is None else hi - m for m, _, hi in got]])
        err = np.maximum(np.nan_to_num(err), 0.0)  # matplotlib refuses a bound a rounding error past its mean
        ax.bar(x + (k - (len(planners) - 1) / 2) * width, mean, width, yerr=err, capsize=2, label=pl)
    ax.set_xticks(x, scenarios, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(ylabel, fontsize=9)
    ax.set_title(f"error bars: {interval}", fontsize=8, loc="left")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
    return to_svg(fig)


def bench_html(rows: list[dict], scenarios: list[str], planners: list[str], command: str, table_md: str) -> str:
    """The comparison report: containment and each metric per scenario and planner, then table1.md."""
    from pyroswarm.mission.bench import groups, mean_ci

    names = {s: next((r["scenario"] for r in rows if r["scenario_arg"] == s), s) for s in scenarios}
    labels = [names[s] for s in scenarios]
    contain: dict = {}
    vals: dict[str, dict] = {key: {} for key, _ in METRICS}
    for s, pl, rs, (_, share, lo, hi), per_slot in groups(rows, scenarios, planners):
        contain[(names[s], pl)] = (100 * share, 100 * lo, 100 * hi)
        for key, _ in METRICS:
            ci = mean_ci(per_slot if key == "solve_time_per_slot_s" else [r.get(key) for r in rs])
            if ci is not None:
                m, h = ci
                vals[key][(names[s], pl)] = (m, None if h is None else m - h, None if h is None else m + h)
    charts = [("Containment", _grouped(labels, planners, contain, "episodes extinguished (%)",
                                       "Wilson 95 % interval"))]
    charts += [(label[0].upper() + label[1:], _grouped(labels, planners, vals[key], label,
                                                     "95 % t interval over episodes (none for one)"))
               for key, label in METRICS]
    body = "\n".join(f"<h2>{html.escape(t)}</h2>\n{svg}" for t, svg in charts)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>pyroswarm bench</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}}pre{{white-space:pre-wrap;
font-size:12px;background:#f6f6f6;padding:8px}}svg{{max-width:100%;height:auto}}</style></head><body>
<h1>pyroswarm bench: {len(planners)} planners on {len(scenarios)} scenarios</h1>
<p>Reproduce with:</p>
<pre id="command">{html.escape(command)}</pre>
{body}
<h2>The tables (table1.md)</h2>
<pre id="tables">{html.escape(table_md)}</pre>
</body></html>
"""
