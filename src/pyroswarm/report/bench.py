"""The bench's report.html: the planners compared per scenario, with 95 % intervals (matplotlib charts
inline, self-contained), beside table1.md and summary.csv."""

from __future__ import annotations

import html

import numpy as np

from pyroswarm.report.charts import pyplot, to_svg
from pyroswarm.stats import groups, mean_ci, ran

# one colour per planner in every report (matplotlib's tab10 by a fixed order); any other planner
# gets one of the rest by a hash of its name, so it too keeps its colour from report to report
PLANNER_COLOURS = {
    "mip-ccro": "#1f77b4",
    "greedy": "#ff7f0e",
    "greedy-threat": "#2ca02c",
    "rollout": "#d62728",
    "clairvoyant": "#9467bd",
    "mip": "#8c564b",
    "ga": "#e377c2",
    "none": "#7f7f7f",
    "benders": "#bcbd22",
}
_SPARE = ("#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2")
# costs within this share of each other are a tie (episodes of two planners are often the very same)
TIE = 1e-3


def colour(planner: str) -> str:
    import zlib

    return PLANNER_COLOURS.get(planner) or _SPARE[zlib.crc32(planner.encode()) % len(_SPARE)]


METRICS = (
    ("burn_cost", "burn cost (value of cells burned)"),
    ("moves", "distance flown (cells)"),
    ("mission_cost", "mission cost (the scenario's weights)"),
    ("solve_time_per_slot_s", "planner seconds per slot"),
)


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
        err = np.array(
            [[0.0 if lo is None else m - lo for m, lo, _ in got], [0.0 if hi is None else hi - m for m, _, hi in got]]
        )
        err = np.maximum(np.nan_to_num(err), 0.0)  # matplotlib refuses a bound a rounding error past its mean
        ax.bar(x + (k - (len(planners) - 1) / 2) * width, mean, width, yerr=err, capsize=2, label=pl, color=colour(pl))
    ax.set_xticks(x, scenarios, rotation=20, ha="right", fontsize=8)
    means = np.array([v[0] for v in values.values()], dtype=float)
    pos = means[np.isfinite(means) & (means > 0)]
    if len(pos) and pos.max() / pos.min() > 50:  # one big scenario would flatten the rest on a linear scale
        ax.set_yscale("log")
        ylabel += " (log scale)"
    ax.set_ylabel(ylabel, fontsize=9)
    ax.set_title(f"error bars: {interval}", fontsize=8, loc="left")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
    return to_svg(fig)


def scenario_costs(rows: list[dict], scenarios: list[str], planners: list[str]) -> dict[str, dict[str, float]]:
    """{scenario name: {planner: mean mission cost}} over the episodes that ran."""

    out: dict[str, dict[str, float]] = {}
    for _arg, pl, rs, _, _ in groups(rows, scenarios, planners):
        name = rs[0]["scenario"]
        out.setdefault(name, {})[pl] = float(np.mean([r["mission_cost"] for r in rs]))
    return out


def win_tie_loss(costs: dict[str, dict[str, float]], planner: str, ref: str) -> tuple[int, int, int]:
    """Scenarios where `planner`'s mean mission cost is below `ref`'s, within TIE of it, above it."""
    w = t = l = 0
    for c in costs.values():
        if planner in c and ref in c:
            a, b = c[planner], c[ref]
            if abs(a - b) <= TIE * max(abs(a), abs(b), 1.0):
                t += 1
            elif a < b:
                w += 1
            else:
                l += 1
    return w, t, l


def profile(costs: dict[str, dict[str, float]], planners: list[str], shift: float = 1.0):
    """The Dolan-More performance profile: per planner, the sorted ratios (cost + shift) / (best cost
    + shift) over the scenarios every planner ran (the shift keeps a zero-cost scenario comparable);
    rho(tau) is the share of ratios <= tau."""
    common = [c for c in costs.values() if all(p in c for p in planners)]
    out = {}
    for p in planners:
        out[p] = np.sort([(c[p] + shift) / (min(c.values()) + shift) for c in common])
    return out


def _plain_log(axis) -> None:
    """Plain numbers (0.5, 1, 2, 5) on a log axis instead of powers of ten."""
    from matplotlib.ticker import FuncFormatter

    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    axis.set_major_formatter(fmt)
    axis.set_minor_formatter(fmt)


def _profile_svg(prof: dict[str, np.ndarray]) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    top = max((float(r.max()) for r in prof.values() if len(r)), default=1.0)
    for p, r in prof.items():
        if len(r):
            tau = np.concatenate([[1.0], r, [max(top, 1.0) * 1.05]])
            rho = np.concatenate([[np.mean(r <= 1.0)], np.arange(1, len(r) + 1) / len(r), [1.0]])
            ax.step(tau, rho, where="post", label=p, color=colour(p))
    ax.set_xscale("log")
    _plain_log(ax.xaxis)
    ax.tick_params(axis="x", which="minor", labelsize=7)
    ax.set_xlabel("tau: mission cost within tau x the best planner's (log scale)", fontsize=9)
    ax.set_ylabel("share of scenarios", fontsize=9)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="lower right", frameon=False, fontsize=8)
    return to_svg(fig)


def _paired_svg(costs: dict[str, dict[str, float]], planners: list[str], ref: str) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    for p in planners:
        if p == ref:
            continue
        r = np.sort([(c[p] + 1.0) / (c[ref] + 1.0) for c in costs.values() if p in c and ref in c])
        if len(r):
            ax.plot(np.arange(1, len(r) + 1), r, marker=".", label=p, color=colour(p))
    ax.axhline(1.0, color=colour(ref), lw=1, ls="--", label=f"{ref} (= 1)")
    from matplotlib.ticker import MaxNLocator

    ax.set_yscale("log")
    _plain_log(ax.yaxis)
    ax.tick_params(axis="y", which="minor", labelsize=7)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("scenarios, sorted by the ratio", fontsize=9)
    ax.set_ylabel(f"mission cost / {ref}'s (log scale)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper left", frameon=False, fontsize=8)
    return to_svg(fig)


_SORTER = """<script>
document.querySelectorAll("table.sortable th").forEach(function (th, k) {
  th.addEventListener("click", function () {
    var body = th.closest("table").tBodies[0], rows = Array.from(body.rows);
    var up = th.dataset.dir !== "up"; th.dataset.dir = up ? "up" : "down";
    rows.sort(function (a, b) {
      var x = a.cells[th.cellIndex].dataset.v || a.cells[th.cellIndex].textContent;
      var y = b.cells[th.cellIndex].dataset.v || b.cells[th.cellIndex].textContent;
      var nx = parseFloat(x), ny = parseFloat(y);
      var c = (isNaN(nx) || isNaN(ny)) ? x.localeCompare(y) : nx - ny;
      return up ? c : -c;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  });
});
</script>"""


def _table(table_id: str, heads: list[str], rows: list[list]) -> str:
    """A sortable HTML table (click a heading); numbers keep their value in data-v."""

    def cell(v) -> str:
        if isinstance(v, float):
            return f'<td data-v="{v:.9g}">{v:,.3f}</td>' if abs(v) < 10 else f'<td data-v="{v:.9g}">{v:,.1f}</td>'
        return f"<td>{html.escape(str(v))}</td>"

    head = "".join(f"<th>{html.escape(h)}</th>" for h in heads)
    body = "\n".join("<tr>" + "".join(cell(v) for v in r) + "</tr>" for r in rows)
    return f'<table id="{table_id}" class="sortable"><thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table>'


def comparison_html(rows: list[dict], scenarios: list[str], planners: list[str]) -> str:
    """The comparison against a reference planner (greedy where it ran, else the first): per planner
    its total cost ratio and win / tie / loss counts, the per-scenario means, the paired ratios and
    the performance profile."""

    costs = scenario_costs(rows, scenarios, planners)
    ran_pl = [p for p in planners if any(p in c for c in costs.values())]
    if not ran_pl:
        return ""
    ref = "greedy" if "greedy" in ran_pl else ran_pl[0]
    done = ran(rows)
    over = []
    for p in ran_pl:
        both = [c for c in costs.values() if p in c and ref in c]
        total = sum(c[p] for c in both) / max(sum(c[ref] for c in both), 1e-12) if both else float("nan")
        eps = [r for r in done if r["planner"] == p]
        contained = 100.0 * np.mean([bool(r["extinguished"]) for r in eps]) if eps else float("nan")
        w, t, l = win_tie_loss(costs, p, ref)
        over.append([p, len(eps), contained, float(np.mean([c[p] for c in costs.values() if p in c])), total, w, t, l])
    heads = [
        "planner",
        "episodes",
        "contained (%)",
        "mission cost (mean of scenario means)",
        f"Σ cost / {ref}'s",
        f"wins vs {ref}",
        "ties",
        "losses",
    ]
    per = [[name, *[c.get(p, float("nan")) for p in ran_pl]] for name, c in costs.items()]
    parts = [
        f"<h2>Against {html.escape(ref)}</h2>",
        f"<p>Scenario by scenario, by mean mission cost (the scenario's weights; lower is better); a tie "
        f"is within {100 * TIE:g} %. Click a heading to sort.</p>",
        _table("overall", heads, over),
        "<h2>Mission cost per scenario (mean over episodes)</h2>",
        _table("per-scenario", ["scenario", *ran_pl], per),
    ]
    if len(costs) > 1 and len(ran_pl) > 1:
        parts += [
            f"<h2>Paired ratios to {html.escape(ref)}</h2>",
            "<p>Each planner's mean mission cost over the reference's on each scenario (both plus 1, so a "
            "fire of no cost compares), sorted.</p>",
            _paired_svg(costs, ran_pl, ref),
            "<h2>Performance profile</h2>",
            "<p>Dolan and More (2002): for each planner the share of scenarios on which its mission cost "
            "(plus 1) is within tau times the best planner's; higher and further left is better.</p>",
            _profile_svg(profile(costs, ran_pl)),
        ]
    return "\n".join(parts)


def bench_html(rows: list[dict], scenarios: list[str], planners: list[str], command: str, table_md: str) -> str:
    """The comparison report: containment and each metric per scenario and planner, then table1.md."""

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
    charts = [("Containment", _grouped(labels, planners, contain, "episodes extinguished (%)", "Wilson 95 % interval"))]
    charts += [
        (
            label[0].upper() + label[1:],
            _grouped(labels, planners, vals[key], label, "95 % t interval over episodes (none for one)"),
        )
        for key, label in METRICS
    ]
    body = "\n".join(f"<h2>{html.escape(t)}</h2>\n{svg}" for t, svg in charts)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>pyroswarm bench</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin-bottom:1em}}th,td{{border:1px solid #ccc;padding:3px 8px}}
th{{background:#f4f4f4;cursor:pointer}}td[data-v]{{text-align:right}}pre{{white-space:pre-wrap;
font-size:12px;background:#f6f6f6;padding:8px}}svg{{max-width:100%;height:auto}}</style></head><body>
<h1>pyroswarm bench: {len(planners)} planners on {len(scenarios)} scenarios</h1>
<p>Reproduce with:</p>
<pre id="command">{html.escape(command)}</pre>
{comparison_html(rows, scenarios, planners)}
{body}
<h2>The tables (table1.md)</h2>
<pre id="tables">{html.escape(table_md)}</pre>
{_SORTER}
</body></html>
"""
