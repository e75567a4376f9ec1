"""Scenario files and `pyroswarm plan` end to end."""

from __future__ import annotations

import json

import pytest

from pyroswarm.cli import main
from pyroswarm.config import bundled_scenarios, load_scenario
from pyroswarm.errors import InputError
from pyroswarm.mission.world import build_world

BIG = "patchy100-eight-fires"  # the bundled big fire


@pytest.fixture
def scenario_text():
    return bundled_scenarios()["sub40-east-wind"].read_text()


def test_bundled_scenario_loads_with_every_section(scenario_text):
    s = load_scenario("sub40-east-wind")
    assert s.general.slot_minutes == 60.0 and s.safety.risk == 0.05 and len(s.bases) == 2
    w = build_world(s)
    assert w.ignitions == (820,) and len(w.drone_base) == 12


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (
            lambda t: t.replace("horizon_slots = 12", "horizon_slot = 12"),
            "unknown key horizon_slot (did you mean 'horizon_slots'?)",
        ),
        (lambda t: t.replace("risk = 0.05", 'risk = "low"'), "safety.risk: expected a number, got str 'low'"),
        (lambda t: t.replace("risk = 0.05", "risk = 1.5"), "safety.risk: expected a number in (0, 1), got 1.5"),
        (lambda t: t.replace("[delivery]", "[delivry]"), "unknown key delivry (did you mean 'delivery'?)"),
        (lambda t: t.replace("row = 39", "row = 45"), "fleet.bases[1] (B) at row 45, col 39 is off the 40x40 grid"),
        (lambda t: t.replace("cells = [820]", "cells = [1]"), "cell 1 (row 0, col 0) of Sub40x40 is non-fuel"),
        (lambda t: t.replace("cells = [820]", "cells = [99999]"), "cell 99999 is out of range"),
        (
            lambda t: t.replace("drones = 6\n[[fleet.bases]]", "drones = 6\ndrone = 1\n[[fleet.bases]]"),
            "fleet.bases[0]: unknown key drone (did you mean 'drones'?)",
        ),
        (lambda t: t + "\n[[[broken", "not valid TOML"),
    ],
)
def test_bad_scenarios(tmp_path, scenario_text, edit, fragment):
    p = tmp_path / "s.toml"
    p.write_text(edit(scenario_text))
    with pytest.raises(InputError) as exc:
        build_world(load_scenario(p))
    assert fragment in str(exc.value), str(exc.value)


def test_plan_cli_json(capsys):
    code = main(["plan", "--scenario", "sub40-east-wind", "--planner", "greedy", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    line = json.loads(out)
    assert {"status", "objective", "runtime_s", "gap", "predicted_burn", "sorties"} <= set(line)
    assert all({"drone", "base", "cell", "order"} <= set(s) for s in line["sorties"])
    code = main(["plan", "--scenario", "sub40-east-wind", "--planner", "mip-ccro", "--time-limit", "10"])
    out, err = capsys.readouterr()
    assert code == 0 and "status optimal" in out, err


def test_plan_cli_bad_planner(capsys):
    code = main(["plan", "--scenario", "sub40-east-wind", "--planner", "mip_ccro"])
    _, err = capsys.readouterr()
    assert code == 2 and "did you mean 'mip-ccro'" in err and err.count("\n") == 1


@pytest.mark.slow
def test_benders_equals_mip_ccro_on_every_bundled_scenario():
    import numpy as np

    from pyroswarm.mission.world import default_surrogate, ignite, slot_instance
    from pyroswarm.plan.planners import PLANNERS

    names = [n for n in bundled_scenarios() if n != BIG]  # a 300-cell slot: docs/plan.md measures it
    assert len(names) == len(bundled_scenarios()) - 1
    for name in names:
        w = build_world(load_scenario(name))
        n = len(w.drone_base)
        inst = slot_instance(w, ignite(w), np.ones(n), np.ones(n, dtype=bool), default_surrogate())
        a = PLANNERS["mip-ccro"](inst, time_limit=60, gap=0.0)
        b = PLANNERS["benders"](inst, time_limit=60, gap=0.0)
        assert b.objective == pytest.approx(a.objective, rel=1e-6), name


def test_predicted_burn_at_the_solution_equals_the_network(tmp_path):
    import re

    import numpy as np

    from pyroswarm.data.features import features
    from pyroswarm.mission.world import default_surrogate, ignite, slot_instance
    from pyroswarm.plan.planners import PLANNERS
    from pyroswarm.predict.model import load_model

    text = re.sub(r"(?m)^burn = .*$", "burn = 40.0", bundled_scenarios()["sub40-east-wind"].read_text())
    p = tmp_path / "s.toml"
    p.write_text(text)
    w = build_world(load_scenario(p))
    state = ignite(w)
    n = len(w.drone_base)
    inst = slot_instance(w, state, np.ones(n), np.ones(n, dtype=bool), default_surrogate())
    res = PLANNERS["mip-ccro"](inst, time_limit=30, gap=0.0)
    assert res.sorties  # with a high burn weight the drones fly
    drops = np.zeros(inst.n_cells)
    for s in res.sorties:
        drops[s.cell] += 1
    q = np.zeros(w.landscape.n_cells, dtype=np.float32)
    q[inst.cells] = np.minimum(drops / inst.drops_needed, 1.0)
    x = features(w.sim, state.take([0]))
    torch_burn = float(load_model("sq").predict(x, q.reshape(1, w.landscape.rows, w.landscape.cols)).sum())
    assert res.predicted_burn == pytest.approx(torch_burn, abs=1e-4)


def test_plan_out_writes_the_json_plan(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "--scenario", "forest20-c", "--planner", "greedy", "--json", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert json.loads(out.read_text()) == printed and printed["sorties"]
    bad = str(tmp_path / "no" / "p.json")
    assert main(["plan", "--scenario", "forest20-c", "--planner", "greedy", "--out", bad]) == 2
    assert "cannot write" in capsys.readouterr().err and not list(tmp_path.glob("**/.p.json.tmp"))
