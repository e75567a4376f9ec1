"""`pyroswarm bench`: the paper's Table 1 -- scenarios x planners x seeds in a process pool.

Writes `episodes.csv` (one row per episode) and `table1.md` (means with 95 % confidence intervals).
An episode whose planner fails (a SolverError: it raised, returned a broken plan, or its solver
failed) is a row with `failed` true and the one-line `error`, its other figures empty; the bench goes
on, and the tables are over the episodes that ran, each saying how many failed.
Intervals: Student t for means (the t quantiles below are the standard two-sided 97.5 % table values,
e.g. Abramowitz and Stegun 26.10, with the normal 1.96 past 30 degrees of freedom), Wilson for the
share of episodes extinguished (containment).
"""

from __future__ import annotations

import csv
import io
import math
import sys
import time
from pathlib import Path

import numpy as np

from pyroswarm.progress import progress_bar
from pyroswarm.stats import groups, mean_ci, n_failed, ran, t975, wilson  # noqa: F401  (bench's tables; tests read them here too)

TABLE1_SCENARIOS = ("forest20-a", "forest20-b", "forest20-c", "forest20-d")
TABLE1_PLANNERS = ("mip", "mip-ccro", "ga", "greedy", "none")


def default_planners() -> tuple[list[str], list[str]]:
    """(the Table 1 planners this installation can run, the messages for those it cannot): a core
    install has no PyGAD, and a default bench should run without it rather than fail."""
    from pyroswarm.errors import InputError
    from pyroswarm.plan.planners import get_planner

    ok, left = [], []
    for name in TABLE1_PLANNERS:
        try:
            get_planner(name)
            ok.append(name)
        except InputError as exc:
            left.append(str(exc))
    return ok, left


COLUMNS = (
    "scenario",
    "planner",
    "seed",
    "extinguished",
    "rounds",
    "burned_cells",
    "value_lost",
    "burn_cost",
    "moves",
    "moves_m",
    "drops",
    "sorties_overrun",
    "battery_swaps",
    "solve_time_total_s",
    "solve_time_max_s",
    "slots",
    "mission_cost",
    "wall_time_s",
    "slots_over_time_limit",
    "failed",
    "error",
)


def _one(task: tuple[str, str, int, float, float, str | None]) -> dict:
    from pyroswarm.config import load_scenario, with_lookahead
    from pyroswarm.errors import SolverError
    from pyroswarm.mission.episode import run_episode

    scenario, planner, seed, time_limit, gap, lookahead = task
    scn = with_lookahead(load_scenario(scenario), lookahead)
    try:
        s = run_episode(scn, planner, seed, time_limit=time_limit, gap=gap).summary
    except SolverError as exc:  # the planner's failure is this episode's result, not the bench's end
        return {
            "scenario": scn.general.name,
            "planner": planner,
            "seed": seed,
            "failed": True,
            "error": " ".join(str(exc).split()),
            "scenario_arg": scenario,
        }
    row = {k: s[k] for k in COLUMNS if k in s}
    row["failed"] = False
    row["solve_time_total_s"] = float(sum(s["solve_time_s"]))
    row["solve_time_max_s"] = float(max(s["solve_time_s"], default=0.0))
    row["scenario_arg"] = scenario
    return row


def _fmt(ci, digits=1) -> str:
    if ci is None:
        return "–"
    m, h = ci
    return f"{m:.{digits}f} (n = 1)" if h is None else f"{m:.{digits}f} ± {h:.{digits}f}"


def table_markdown(rows: list[dict], scenarios: list[str], planners: list[str], seeds: int, command: str) -> str:
    out = [
        f"Produced by `{command}` ({seeds} seeds per cell; mean ± 95 % CI half-width, none for one value; "
        "rounds over the extinguished episodes only; mission cost = the scenario's weights times what "
        "happened (burn x burn cost added, base x bases used per slot, move x metres flown); containment = "
        "share of episodes extinguished within the horizon, Wilson 95 % interval; failed = episodes whose "
        "planner failed, left out of the figures).",
        "",
    ]
    out.append(
        "| scenario | planner | moves (cells) | rounds | burn cost (value lost) | mission cost | "
        "solve time / slot (s) | containment | failed |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|")
    done = {(scn, pl): (rs, c, per_slot) for scn, pl, rs, c, per_slot in groups(rows, scenarios, planners)}
    for scn in scenarios:
        for pl in planners:
            bad = n_failed(rows, pl, scn)
            if (scn, pl) not in done:
                if bad:  # every episode failed: the row says so
                    name = next(r["scenario"] for r in rows if r["scenario_arg"] == scn and r["planner"] == pl)
                    out.append(f"| {name} | {pl} | – | – | – | – | – | – | {bad} of {bad} |")
                continue
            rs, (_, share, lo, hi), per_slot = done[scn, pl]
            out.append(
                f"| {rs[0]['scenario']} | {pl} | {_fmt(mean_ci(r['moves'] for r in rs))} | "
                f"{_fmt(mean_ci(r['rounds'] for r in rs), 2)} | {_fmt(mean_ci(r['burn_cost'] for r in rs))} | "
                f"{_fmt(mean_ci(r['mission_cost'] for r in rs))} | "
                f"{_fmt(mean_ci(per_slot), 3)} | {share:.0%} ({lo:.0%}–{hi:.0%}) | "
                f"{bad} of {bad + len(rs)} |"
            )
    return "\n".join(out) + "\n"


SUMMARY_COLUMNS = (
    "scenario",
    "planner",
    "episodes",
    "failed",
    "contained",
    "containment",
    "containment_low",
    "containment_high",
)
SUMMARY_METRICS = ("burn_cost", "moves", "mission_cost", "rounds", "solve_time_per_slot_s")


def summary_csv(rows: list[dict], scenarios: list[str], planners: list[str]) -> str:
    """table1.md's per-scenario figures as CSV, for plotting: for each metric its mean, the 95 % t
    interval's half-width (empty for one value) and how many episodes it is over; `episodes` counts
    those that ran, `failed` those whose planner failed (left out of the figures)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS + tuple(f"{m}_{x}" for m in SUMMARY_METRICS for x in ("mean", "ci95", "n")))
    for scn, pl, rs, (k, share, lo, hi), per_slot in groups(rows, scenarios, planners):
        vals = {m: [r.get(m) for r in rs] for m in SUMMARY_METRICS[:4]}
        vals["solve_time_per_slot_s"] = per_slot
        line = [rs[0]["scenario"], pl, len(rs), n_failed(rows, pl, scn), k, f"{share:.4f}", f"{lo:.4f}", f"{hi:.4f}"]
        for m in SUMMARY_METRICS:
            ci = mean_ci(vals[m])
            n = sum(v is not None for v in vals[m])
            line += ["", "", n] if ci is None else [f"{ci[0]:.6g}", "" if ci[1] is None else f"{ci[1]:.6g}", n]
        w.writerow(line)
    return buf.getvalue()


def _pct(ci) -> str:
    if ci is None:
        return "–"
    return f"{ci[0]:+.1%}" if ci[1] is None else f"{ci[0]:+.1%} ± {ci[1]:.1%}"


def _scenario_means(rows: list[dict], scn: str, pl: str) -> dict | None:
    rs = [r for r in ran(rows) if r["scenario_arg"] == scn and r["planner"] == pl]
    if not rs:
        return None
    return {
        "contained": sum(1 for r in rs if r["extinguished"]),
        "n": len(rs),
        "burn": float(np.mean([r["burn_cost"] for r in rs])),
        "moves": float(np.mean([r["moves"] for r in rs])),
        "cost": float(np.mean([r["mission_cost"] for r in rs])),
        "wall": float(np.mean([r.get("wall_time_s") or 0.0 for r in rs])),
    }


def summary_markdown(rows: list[dict], scenarios: list[str], planners: list[str]) -> str:
    """One over-all table per reference that ran (`greedy`, the baseline to beat, `greedy-threat`, the
    dispatcher's threat-first rule, `rollout`, the
    reference that measures what the predictor costs, and `clairvoyant`, which sees the episode's own
    future and so bounds what any planner can do), or a plain one if none did; with `clairvoyant`,
    also every planner's regret to it, scenario by scenario and in total (`regret_markdown`)."""
    refs = [r for r in ("greedy", "greedy-threat", "rollout", "clairvoyant") if r in planners] or [None]
    out = "\n".join(_summary(rows, scenarios, planners, ref) for ref in refs)
    return out + ("\n" + regret_markdown(rows, scenarios, planners) if "clairvoyant" in planners else "")


def regret(cost: float, ref: float) -> float:
    """(cost - ref) / ref; 0 when both are 0, inf when only the reference's is (nothing to divide by)."""
    if ref > 0:
        return (cost - ref) / ref
    return 0.0 if cost == ref else math.inf


def regret_markdown(rows: list[dict], scenarios: list[str], planners: list[str], ref: str = "clairvoyant") -> str:
    """Every planner's regret to `ref` in mission cost, (mean cost - ref's mean cost) / ref's mean
    cost, one row per scenario where both ran, and in total (sum of the scenario means over the sum of
    ref's, minus 1)."""
    others = [p for p in planners if p != ref]
    out = [
        f"### Regret to {ref}",
        "",
        f"(mission cost − {ref}'s) / {ref}'s, each over the scenario's mean mission cost; total: Σ of the "
        f"scenario means over Σ of {ref}'s, − 1.",
        "",
        f"| scenario | {ref} mission cost | " + " | ".join(f"{p} regret" for p in others) + " |",
        "|---|---|" + "---|" * len(others),
    ]
    sums = {p: 0.0 for p in others}
    ref_sum = {p: 0.0 for p in others}
    for scn in scenarios:
        b = _scenario_means(rows, scn, ref)
        if b is None:
            continue
        cells = []
        for p in others:
            a = _scenario_means(rows, scn, p)
            if a is None:
                cells.append("–")
                continue
            sums[p] += a["cost"]
            ref_sum[p] += b["cost"]
            cells.append(f"{regret(a['cost'], b['cost']):+.1%}")
        name = next(r["scenario"] for r in rows if r["scenario_arg"] == scn and r["planner"] == ref)
        out.append(f"| {name} | {b['cost']:.1f} | " + " | ".join(cells) + " |")
    out.append("| **total** | – | " + " | ".join(f"{regret(sums[p], ref_sum[p]):+.1%}" for p in others) + " |")
    return "\n".join(out) + "\n"


def _summary(rows: list[dict], scenarios: list[str], planners: list[str], ref: str | None) -> str:
    """Over all scenarios: each planner's containment, burn, flying and time, and how it fares scenario
    by scenario against the reference `ref`: where it contains at least
    as many episodes, burns at most the reference's x 1.05 + 1 cell, flies no more; and its regret,
    the relative excess of its mean burn over the reference's, and of its mean mission cost (the
    weighted objective every planner minimizes: `mission_cost` of summary.json)."""
    out = [f"### Over all {len(scenarios)} scenarios{f', against {ref}' if ref else ''}", ""]
    head = (
        "| planner | episodes | failed | containment | burn cost (value lost) | moves (cells) | mission cost | "
        "solve time / slot (s) |"
    )
    sep = "|---|---|---|---|---|---|---|---|"
    if ref:
        head += (
            f" contains ≥ {ref} | burn ≤ {ref} × 1.05 + 1 | flies ≤ {ref} | burn regret to {ref} (mean, 95 % CI) |"
            f" Σ burn / Σ {ref} burn | cost regret to {ref} | Σ moves / Σ {ref} moves |"
            f" Σ cost / Σ {ref} cost | compute / {ref}'s |"
        )
        sep += "---|---|---|---|---|---|---|---|---|"
    out += [head, sep]
    for pl in planners:
        rs = [r for r in ran(rows) if r["planner"] == pl]
        bad = n_failed(rows, pl)
        if not rs:
            if bad:
                out.append(f"| {pl} | 0 | {bad} |" + " – |" * (head.count("|") - 4))
            continue
        k = sum(1 for r in rs if r["extinguished"])
        share, lo, hi = wilson(k, len(rs))
        per_slot = [r["solve_time_total_s"] / max(r["slots"], 1) for r in rs]
        line = (
            f"| {pl} | {len(rs)} | {bad} | {share:.0%} ({lo:.0%}–{hi:.0%}) | "
            f"{_fmt(mean_ci(r['burn_cost'] for r in rs))} | "
            f"{_fmt(mean_ci(r['moves'] for r in rs))} | {_fmt(mean_ci(r['mission_cost'] for r in rs))} | "
            f"{_fmt(mean_ci(per_slot), 3)} |"
        )
        if ref:
            c_ok = b_ok = m_ok = 0
            regret, mine, theirs, cregret, mv, mv_ref = [], 0.0, 0.0, [], 0.0, 0.0
            cost, cost_ref, wall, wall_ref = 0.0, 0.0, 0.0, 0.0
            n = 0
            for scn in scenarios:
                a, b = _scenario_means(rows, scn, pl), _scenario_means(rows, scn, ref)
                if a is None or b is None:
                    continue
                n += 1
                c_ok += a["contained"] >= b["contained"]
                b_ok += a["burn"] <= b["burn"] * 1.05 + 1.0
                m_ok += a["moves"] <= b["moves"] + 1e-9
                regret.append((a["burn"] - b["burn"]) / max(b["burn"], 1.0))
                cregret.append((a["cost"] - b["cost"]) / max(abs(b["cost"]), 1.0))
                mine += a["burn"]
                theirs += b["burn"]
                mv += a["moves"]
                mv_ref += b["moves"]
                cost += a["cost"]
                cost_ref += b["cost"]
                wall += a["wall"]
                wall_ref += b["wall"]
            rg, cg = mean_ci(regret), mean_ci(cregret)
            line += (
                f" {c_ok}/{n} | {b_ok}/{n} | {m_ok}/{n} | "
                f"{_pct(rg)} | {mine / theirs if theirs > 0 else float('nan'):.3f} | {_pct(cg)} | "
                f"{mv / mv_ref if mv_ref > 0 else float('nan'):.3f} | "
                f"{cost / cost_ref if cost_ref > 0 else float('nan'):.3f} | "
                f"{wall / wall_ref if wall_ref > 0 else float('nan'):.2f} |"
            )
        out.append(line)
    return "\n".join(out) + "\n"


def run_bench(
    out: Path,
    scenarios: list[str] | None,
    planners: list[str],
    seeds: int,
    *,
    seed0: int = 0,
    workers: int | None = None,
    time_limit: float = 30.0,
    gap: float = 1e-3,
    backend: str = "process",
    address: str | None = None,
    suite: str | None = None,
    lookahead: str | None = None,
) -> str:
    """Run the bench; with suite = 'random:N[:SEED]' (or 'values:N[:SEED]', scenarios with values at risk
    only) the suite's N scenario files are drawn (added to
    `scenarios`, which then default to none) and written to out/suite/; `lookahead` overrides every
    scenario's objective.lookahead ("slot": the paper's one-slot objective)."""
    import shutil
    import tempfile

    from pyroswarm.parallel import check_backend

    check_backend(backend, address)
    how = {
        "seed0": seed0,
        "workers": workers,
        "time_limit": time_limit,
        "gap": gap,
        "lookahead": lookahead,
        "backend": backend,
        "address": address,
    }
    if suite is None:
        return _run(out, scenarios, planners, seeds, suite=None, suite_dir=None, **how)
    from pyroswarm.mission.suite import parse_suite, write_suite

    n, sseed, kind = parse_suite(suite, kinds=True)
    suite_dir = Path(tempfile.mkdtemp(prefix="pyroswarm-suite-"))
    try:
        scenarios = list(scenarios or []) + [str(p) for p in write_suite(n, sseed, suite_dir, kind=kind)]
        return _run(out, scenarios, planners, seeds, suite=suite, suite_dir=suite_dir, **how)
    finally:
        shutil.rmtree(suite_dir, ignore_errors=True)


def _run(
    out: Path,
    scenarios: list[str] | None,
    planners: list[str],
    seeds: int,
    *,
    seed0: int,
    workers: int | None,
    time_limit: float,
    gap: float,
    suite: str | None,
    suite_dir: Path | None,
    lookahead: str | None,
    backend: str,
    address: str | None,
) -> str:

    from pyroswarm.config import load_scenario, scenario_toml, with_lookahead
    from pyroswarm.plan.planners import get_planner

    scenarios = list(scenarios or TABLE1_SCENARIOS)
    for p in planners:
        get_planner(p)
    texts = []
    for s in scenarios:  # bad files and values fail before the pool starts
        texts.append(scenario_toml(with_lookahead(load_scenario(s), lookahead)))
    tasks = [(s, p, seed0 + k, time_limit, gap, lookahead) for s in scenarios for p in planners for k in range(seeds)]
    named = [s for s in scenarios if suite_dir is None or not s.startswith(str(suite_dir))]
    command = (
        f"pyroswarm bench{f' --scenarios {chr(44).join(named)}' if named else ''}"
        f"{f' --suite {suite}' if suite else ''} --planners {','.join(planners)} --seeds {seeds}"
        f"{'' if seed0 == 0 else f' --seed {seed0}'} --time-limit {time_limit:g} --gap {gap:g}"
        f"{f' --lookahead {lookahead}' if lookahead else ''}"
    )
    from pyroswarm.parallel import run_tasks

    journal = Journal(Path(out), command, texts)
    rows: list = [None] * len(tasks)
    for k, row in journal.resume(len(tasks)).items():
        row["scenario_arg"] = tasks[k][0]
        rows[k] = row
    todo = [k for k in range(len(tasks)) if rows[k] is None]
    if len(todo) < len(tasks):
        print(
            f"bench: resuming from {journal.folder}: {len(tasks) - len(todo)} of {len(tasks)} episodes already run",
            file=sys.stderr,
        )
    t0 = time.perf_counter()
    with progress_bar() as prog:
        finished = len(tasks) - len(todo)
        bar = prog.add_task("bench episodes", total=len(tasks), completed=finished)
        step = max(1, len(tasks) // 10)

        def done(j: int, row: dict) -> None:
            nonlocal finished
            finished += 1
            k = todo[j]
            rows[k] = row
            journal.add(k, row)  # on disk at once: an interrupted or failed bench keeps every episode run
            s = tasks[k]
            prog.update(bar, advance=1, description=f"bench episodes (last: {Path(s[0]).stem} / {s[1]} / seed {s[2]})")
            if not prog.console.is_terminal and (finished % step == 0 or finished == len(tasks)):
                # no live bar in a pipe
                print(f"bench: {finished}/{len(tasks)} episodes, {time.perf_counter() - t0:.0f} s", file=sys.stderr)

        try:
            run_tasks(_one, [tasks[k] for k in todo], backend=backend, workers=workers, address=address, on_result=done)
        except BaseException:
            journal.stopped(rows)
            raise
    journal.close()
    for pl in planners:  # the bench ran to its end; a failing planner is said once, with its first error
        bad = [r for r in rows if r.get("failed") and r["planner"] == pl]
        if bad:
            print(
                f"bench: warning: {len(bad)} of {sum(r['planner'] == pl for r in rows)} episodes of planner "
                f"{pl!r} failed (episodes.csv's failed and error columns); first: {bad[0]['error']}",
                file=sys.stderr,
            )
    try:
        return _write(out, rows, scenarios, planners, seeds, command, suite_dir, journal)
    except BaseException:
        journal.stopped(rows)  # e.g. interrupted while the reports were written: the episodes are kept
        raise


def _write(
    out: Path,
    rows: list[dict],
    scenarios: list[str],
    planners: list[str],
    seeds: int,
    command: str,
    suite_dir: Path | None,
    journal: Journal,
) -> str:
    """The bench's output folder from its rows, staged and swapped in whole; then the journal goes."""
    import shutil

    from pyroswarm.outputs import staged_output

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})
    md = ""
    with staged_output(Path(out), command="bench") as tmp:
        (tmp / "episodes.csv").write_text(buf.getvalue())

        # the reports are made from episodes.csv's rows: one that fails is a warning, never a lost bench
        def tables() -> str:
            text = table_markdown(rows, scenarios, planners, seeds, command)
            if len(scenarios) > 1:  # the over-all tables, with the regret to clairvoyant when it ran
                return text + "\n" + summary_markdown(rows, scenarios, planners)
            if "clairvoyant" in planners:  # one scenario: its regret table all the same
                return text + "\n" + regret_markdown(rows, scenarios, planners)
            return text

        md = _report(tmp / "table1.md", tables) or ""
        _report(tmp / "summary.csv", lambda: summary_csv(rows, scenarios, planners))

        def page() -> str:
            from pyroswarm.report.bench import bench_html

            return bench_html(rows, scenarios, planners, command, md)

        _report(tmp / "report.html", page)
        if suite_dir is not None:
            shutil.copytree(suite_dir, tmp / "suite")
    journal.discard()
    return md


def _report(path: Path, make) -> str | None:
    """Write make()'s text to `path`; if making it fails, a warning naming the file instead."""
    try:
        text = make()
    except Exception as exc:  # a report's bug must not cost the episodes already run
        print(
            f"bench: warning: {path.name} not written ({type(exc).__name__}: {exc}); episodes.csv is complete",
            file=sys.stderr,
        )
        return None
    path.write_text(text)
    return text


# how episodes.csv's columns read back from the journal (csv gives text)
_KINDS = {
    "seed": int,
    "rounds": int,
    "burned_cells": int,
    "drops": int,
    "sorties_overrun": int,
    "battery_swaps": int,
    "slots": int,
    "slots_over_time_limit": int,
    "extinguished": lambda s: s == "True",
    "failed": lambda s: s == "True",
}


class Journal:
    """Episodes written as they finish, one CSV row each (flushed and synced), in a hidden folder
    beside the bench's output (`.NAME.pyroswarm-bench/`): a bench that is interrupted, killed or
    whose report fails keeps every episode it ran, and the same command resumes from them. The
    journal belongs to one bench: its command and scenario texts are hashed into `bench.json`; a
    different bench on that output starts afresh. Removed once the output folder is in place."""

    def __init__(self, out: Path, command: str, scenario_texts: list[str]):
        import hashlib

        self.folder = out.with_name(f".{out.name}.pyroswarm-bench")
        self.key = hashlib.sha256("\0".join([command, *scenario_texts]).encode()).hexdigest()
        self.command = command
        self._fh = None
        self._writer = None

    def resume(self, n_tasks: int) -> dict[int, dict]:
        """The rows of an earlier run of this same bench, by task index (none if there is no such run)."""
        import json
        import shutil

        meta = self.folder / "bench.json"
        try:
            same = json.loads(meta.read_text()).get("key") == self.key
        except (OSError, ValueError, AttributeError):
            same = False
        if not same:
            shutil.rmtree(self.folder, ignore_errors=True)
            return {}
        got: dict[int, dict] = {}
        try:
            with (self.folder / "episodes.csv").open(newline="") as fh:
                for raw in csv.DictReader(fh):
                    try:
                        k = int(raw.pop("task"))
                        row = {
                            c: (
                                None
                                if raw[c] == ""
                                else _KINDS.get(c, float)(raw[c])
                                if c not in ("scenario", "planner", "error")
                                else raw[c]
                            )
                            for c in COLUMNS
                        }
                    except (KeyError, ValueError, TypeError):
                        continue  # a row cut short by a kill: run that episode again
                    if 0 <= k < n_tasks and not row["failed"]:  # a failed episode is tried again
                        got[k] = row
        except OSError:
            return {}
        return got

    def _open(self) -> None:
        import json

        self.folder.mkdir(exist_ok=True)
        meta = self.folder / "bench.json"
        if not meta.exists():
            meta.write_text(json.dumps({"key": self.key, "command": self.command}) + "\n")
        path = self.folder / "episodes.csv"
        new = not path.exists() or path.stat().st_size == 0
        self._fh = path.open("a", newline="")
        self._writer = csv.DictWriter(
            self._fh, fieldnames=("task",) + COLUMNS, extrasaction="ignore", lineterminator="\n"
        )
        if new:
            self._writer.writeheader()
        elif not path.read_bytes().endswith(b"\n"):
            self._fh.write("\n")  # a row cut short by a kill stays alone on its line

    def add(self, k: int, row: dict) -> None:
        import os

        if self._fh is None:
            self._open()
        self._writer.writerow({"task": k, **{c: ("" if row.get(c) is None else row.get(c)) for c in COLUMNS}})
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def stopped(self, rows: list) -> None:
        """Close the journal after the bench stopped early, saying where its episodes are kept."""
        self.close()
        kept = sum(r is not None for r in rows)
        if kept and (self.folder / "episodes.csv").exists():
            print(
                f"bench: stopped; {kept} of {len(rows)} episodes are kept in {self.folder / 'episodes.csv'}; "
                "the same command resumes from them",
                file=sys.stderr,
            )

    def discard(self) -> None:
        import shutil

        self.close()
        shutil.rmtree(self.folder, ignore_errors=True)
