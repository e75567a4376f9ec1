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


def test_a_run_folders_scenario_file_flies_the_episode_again(tmp_path, capsys):
    """scenario.toml records the run's planner and seed: `run --scenario` on it alone reruns it."""
    from pyroswarm.mission.episode import TIMING_KEYS

    assert run(capsys, "run", "--scenario", "forest20-c", "--planner", "greedy", "--seed", 7,
               "--out", tmp_path / "a")[0] == 0
    text = (tmp_path / "a" / "scenario.toml").read_text()
    assert 'planner = "greedy"' in text and "seed = 7" in text
    code, _, err = run(capsys, "run", "--scenario", tmp_path / "a" / "scenario.toml", "--out", tmp_path / "b")
    assert code == 0, err
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("a", "b"))
    for key in (*TIMING_KEYS, "scenario"):
        a.pop(key, None)
        b.pop(key, None)
    assert a == b and a["planner"] == "greedy" and a["seed"] == 7
    code, _, err = run(capsys, "run", "--scenario", "forest20-c", "--out", tmp_path / "c")
    assert code == 2 and "give --planner" in err


def test_sorties_csv_says_whose_rows_they_are_and_what_its_minutes_count_from(tmp_path, capsys):
    import csv

    assert run(capsys, "run", "--scenario", "forest20-a", "--planner", "greedy", "--seed", 4,
               "--out", tmp_path / "r")[0] == 0
    rows = list(csv.DictReader((tmp_path / "r" / "sorties.csv").open()))
    assert rows and {(r["scenario"], r["planner"], r["seed"]) for r in rows} == {("forest20-a", "greedy", "4")}
    assert {"depart_min_from_slot_start", "drop_min_from_slot_start", "return_min_from_slot_start"} <= set(rows[0])
