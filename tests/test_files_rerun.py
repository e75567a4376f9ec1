"""Files that rerun and join: plan's first slot is run's, the default bench runs what is installed."""

from __future__ import annotations

import json

from pyroswarm.cli import main


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_takes_the_scenarios_seed_and_plans_runs_first_slot(tmp_path, capsys):
    """Without --seed, plan's first slot is run's slot 0 (both take the scenario's seed): the same
    greedy sorties, cell by cell."""
    import csv

    code, out, err = run(capsys, "plan", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--json")
    assert code == 0, err
    planned = {(s["drone"], s["cell"]) for s in json.loads(out)["sorties"]}
    assert run(capsys, "run", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--out", tmp_path / "r")[0] == 0
    flown = {(int(r["drone"]), int(r["cell"])) for r in csv.DictReader((tmp_path / "r" / "sorties.csv").open())
             if r["slot"] == "0"}
    assert planned and planned == flown
    code, out, _ = run(capsys, "plan", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--json",
                       "--seed", 12345)
    assert code == 0


def test_bench_defaults_to_the_planners_this_installation_has(monkeypatch):
    """Without PyGAD the default bench leaves out ga and says why; with it, all five run."""
    import importlib.util

    from pyroswarm.mission.bench import TABLE1_PLANNERS, default_planners

    real = importlib.util.find_spec
    if real("pygad") is not None:
        assert default_planners() == (list(TABLE1_PLANNERS), [])
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pygad" else real(name, *a))
    ok, left = default_planners()
    assert ok == [p for p in TABLE1_PLANNERS if p != "ga"]
    assert len(left) == 1 and "pip install 'pyroswarm[ga]'" in left[0]
