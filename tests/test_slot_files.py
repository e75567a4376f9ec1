"""Slot instances as data: the slot file round trip, the .cip model against our own solve,
`pyroswarm instances`, and `plan --run DIR --slot K` / `plan --instance FILE` with their errors."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.errors import InputError
from pyroswarm.mission.env import MissionEnv
from pyroswarm.plan import SlotInstance, build_model, solve
from pyroswarm.plan.result import score
from pyroswarm.plan.slotfile import ARRAYS


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _slot(scenario="sub40-two-fronts", seed=0):
    env = MissionEnv(scenario)
    obs, _ = env.reset(seed=seed)
    return obs.instance


def test_a_saved_slot_loads_back_to_the_same_instance(tmp_path):
    inst = _slot()
    inst.save(tmp_path / "s.json", {"scenario": "sub40-two-fronts", "slot": 0})
    back = SlotInstance.load(tmp_path / "s.json")
    for key in (*ARRAYS, "future", "quenched_value", "threat"):
        a, b = getattr(inst, key), getattr(back, key)
        assert a.dtype == b.dtype and np.array_equal(a, b), key
    assert back.base_names == inst.base_names and back.weights == inst.weights and back.context is None
    plan = solve(replace(inst, context=None), "greedy").sorties
    assert score(back, plan).objective == score(inst, plan).objective  # the epigraph came back whole
    assert json.loads((tmp_path / "s.json").read_text())["meta"] == {"scenario": "sub40-two-fronts", "slot": 0}


def test_scip_resolving_the_model_gives_our_objective(tmp_path):
    import pyscipopt

    inst = SlotInstance.load(_slot().save(tmp_path / "s.json")[0])
    ours = solve(inst, "mip-ccro", gap=1e-7)
    build_model(inst).writeProblem(str(tmp_path / "s.cip"), verbose=False)
    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(tmp_path / "s.cip"))
    m.setParam("limits/gap", 1e-7)
    m.optimize()
    assert m.getStatus() == "optimal"
    assert m.getObjVal() == pytest.approx(ours.objective, rel=1e-5)


def test_a_broken_slot_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(InputError, match="expected a pyroswarm-slot file"):
        SlotInstance.load(bad)
    inst = _slot("forest20-a")
    path, npz = inst.save(tmp_path / "s.json")
    npz.unlink()
    code, _, err = run(capsys, "plan", "--instance", path, "--planner", "greedy")
    assert code == 2 and "incomplete slot instance" in err and len(err.strip().splitlines()) == 1


def test_instances_writes_every_slot_and_plan_replays_a_runs_slot(tmp_path, capsys):
    code, _, err = run(
        capsys, "instances", "--scenario", "forest20-a", "--planner", "greedy", "--seed", 3, "--out", tmp_path / "ins"
    )
    assert code == 0, err
    slots = sorted((tmp_path / "ins").glob("slot-*.json"))
    code, _, err = run(
        capsys, "run", "--scenario", "forest20-a", "--planner", "greedy", "--seed", 3, "--out", tmp_path / "run"
    )
    assert code == 0, err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert len(slots) == len(summary["status"])  # one file per planned slot
    for f in slots:
        assert f.with_suffix(".npz").exists() and f.with_suffix(".cip").exists()
    k = len(slots) - 1
    from pyroswarm.mission.replay import replay_to_slot

    env, _ = replay_to_slot(tmp_path / "run", k)
    written = SlotInstance.load(slots[k])
    assert np.array_equal(env.obs.instance.cells, written.cells)  # the run's slot k, reached again
    assert np.array_equal(env.obs.instance.future, written.future)
    code, out, err = run(capsys, "plan", "--run", tmp_path / "run", "--slot", k, "--planner", "greedy", "--json")
    assert code == 0, err
    got = json.loads(out)
    assert got["planner"] == "greedy" and got["sorties"]
    code, out, err = run(capsys, "plan", "--instance", slots[k], "--planner", "greedy", "--json")
    assert code == 0 and json.loads(out)["sorties"] == got["sorties"]  # the same slot either way


def test_plan_slot_errors_name_what_is_wrong(tmp_path, capsys):
    code, _, err = run(capsys, "plan", "--scenario", "forest20-a", "--slot", 1, "--planner", "greedy")
    assert code == 2 and "--slot needs --run" in err
    code, _, err = run(capsys, "plan", "--planner", "greedy")
    assert code == 2 and "give one of --scenario" in err
    assert run(capsys, "run", "--scenario", "forest20-a", "--planner", "greedy", "--out", tmp_path / "r")[0] == 0
    code, _, err = run(capsys, "plan", "--run", tmp_path / "r", "--slot", 50, "--planner", "greedy")
    assert code == 2 and "planned slots 0.." in err
    # a run folder whose plans were changed no longer replays: an error, not another slot
    csv = tmp_path / "r" / "sorties.csv"
    lines = csv.read_text().splitlines()
    slot = lines[0].split(",").index("slot")
    csv.write_text("\n".join([lines[0]] + [ln for ln in lines[1:] if ln.split(",")[slot] != "0"]) + "\n")
    code, _, err = run(capsys, "plan", "--run", tmp_path / "r", "--slot", 1, "--planner", "greedy")
    assert code == 2 and "slots.csv says" in err
