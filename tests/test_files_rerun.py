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
    flown = {
        (int(r["drone"]), int(r["cell"]))
        for r in csv.DictReader((tmp_path / "r" / "sorties.csv").open())
        if r["slot"] == "0"
    }
    assert planned and planned == flown
    code, out, _ = run(
        capsys, "plan", "--scenario", "sub40-two-fronts", "--planner", "greedy", "--json", "--seed", 12345
    )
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

    assert (
        run(capsys, "run", "--scenario", "forest20-c", "--planner", "greedy", "--seed", 7, "--out", tmp_path / "a")[0]
        == 0
    )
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

    assert (
        run(capsys, "run", "--scenario", "forest20-a", "--planner", "greedy", "--seed", 4, "--out", tmp_path / "r")[0]
        == 0
    )
    rows = list(csv.DictReader((tmp_path / "r" / "sorties.csv").open()))
    assert rows and {(r["scenario"], r["planner"], r["seed"]) for r in rows} == {("forest20-a", "greedy", "4")}
    assert {"depart_min_from_slot_start", "drop_min_from_slot_start", "return_min_from_slot_start"} <= set(rows[0])


def _scenario_dir(tmp_path, weather: str | None = "Weathers/Weather1.csv"):
    """A scenario file beside a copy of Sub20x20 named `land`, the instance given relative to it."""
    import shutil

    from pyroswarm.config import load_scenario, scenario_toml
    from pyroswarm.fire.landscape import bundled_instance_dir

    d = tmp_path / "project"
    shutil.copytree(bundled_instance_dir("Sub20x20"), d / "land")
    text = scenario_toml(load_scenario("forest20-a")).replace('instance = "Sub20x20"', 'instance = "land"')
    if weather is not None:
        text = text.replace("[weather]\n", f'[weather]\nfile = "{weather}"\n', 1)
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(("ws_kmh", "wd_deg", "ffmc", "bui")))
    (d / "s.toml").write_text(text + "\n")
    return d


def test_relative_paths_resolve_against_the_scenarios_folder(tmp_path, monkeypatch):
    from pyroswarm.config import load_scenario, scenario_toml
    from pyroswarm.mission.world import build_world

    d = _scenario_dir(tmp_path)
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    world = build_world(load_scenario(d / "s.toml"))
    assert world.landscape.folder.resolve() == (d / "land").resolve()
    # a weather file named beside the scenario, not in the instance
    (d / "w.csv").write_text((d / "land" / "Weathers" / "Weather2.csv").read_text())
    text = (d / "s.toml").read_text().replace('file = "Weathers/Weather1.csv"', 'file = "w.csv"')
    (d / "t.toml").write_text(text)
    assert build_world(load_scenario(d / "t.toml")).weather is not None
    # the resolved file loads back from anywhere (a run folder's copy)
    (tmp_path / "copy.toml").write_text(scenario_toml(load_scenario(d / "t.toml")))
    elsewhere = tmp_path / "x"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert build_world(load_scenario(tmp_path / "copy.toml")).landscape.rows == world.landscape.rows


def test_a_weather_file_in_both_places_is_refused_in_one_line(tmp_path, capsys):
    d = _scenario_dir(tmp_path)
    (d / "Weathers").mkdir()
    (d / "Weathers" / "Weather1.csv").write_text((d / "land" / "Weathers" / "Weather3.csv").read_text())
    code, _, err = run(capsys, "run", "--scenario", d / "s.toml", "--planner", "none", "--out", tmp_path / "r")
    assert code == 2 and "names two files" in err and len(err.strip().splitlines()) == 1


def test_a_folder_in_the_working_folder_never_shadows_a_bundled_instance(tmp_path, monkeypatch):
    from pyroswarm.config import load_scenario
    from pyroswarm.fire.landscape import bundled_instance_dir
    from pyroswarm.mission.world import build_world

    (tmp_path / "Sub20x20").mkdir()  # an empty folder of the bundled name
    monkeypatch.chdir(tmp_path)
    world = build_world(load_scenario("forest20-a"))
    assert world.landscape.folder.resolve() == bundled_instance_dir("Sub20x20").resolve()
