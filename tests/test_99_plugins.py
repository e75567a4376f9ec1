"""Your own planner: the public API (`pyroswarm.plan`), `--planner package.module:function`, and the
entry-point group pyroswarm.planners, in `plan`, `run` and `bench`."""

from __future__ import annotations

import csv
import json
import sys
import textwrap

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.errors import InputError
from pyroswarm.plan import PlanResult, check_plan, get_planner, register_planner, solve

PLUGIN = '''
from pyroswarm.plan import PlanResult, Status, order_sorties
from pyroswarm.plan.planners import plan_greedy


def nearest_only(instance, *, time_limit, gap, seed):
    """greedy's plan, renamed: enough to see it run everywhere."""
    plan = plan_greedy(instance)
    pairs = [(s.drone, s.cell) for s in plan.sorties]
    return PlanResult.from_plan("nearest-only", Status.HEURISTIC, instance, order_sorties(instance, pairs))


def not_a_plan(instance, *, time_limit, gap, seed):
    return {"sorties": []}


VALUE = 3
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    (tmp_path / "my_planners.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "my_planners"
    sys.modules.pop("my_planners", None)


def _instance(name="forest20-c"):
    from pyroswarm.config import load_scenario
    from pyroswarm.mission.world import build_world, default_surrogate, ignite, slot_instance

    w = build_world(load_scenario(name))
    n = len(w.drone_base)
    return slot_instance(w, ignite(w), np.ones(n), np.ones(n, dtype=bool), default_surrogate())


def test_module_path_planner_runs_in_plan_run_and_bench(plugin, tmp_path, capsys):
    name = f"{plugin}:nearest_only"
    assert main(["plan", "--scenario", "forest20-c", "--planner", name, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["planner"] == "nearest-only" and out["sorties"]
    assert main(["run", "--scenario", "forest20-c", "--planner", name, "--out", str(tmp_path / "run")]) == 0
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["planner"] == name
    assert "nearest_only" in (tmp_path / "run" / "report.html").read_text()
    assert (
        main(
            [
                "bench",
                "--scenarios",
                "forest20-c",
                "--planners",
                f"greedy,{name}",
                "--seeds",
                "2",
                "--workers",
                "1",
                "--out",
                str(tmp_path / "bench"),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((tmp_path / "bench" / "episodes.csv").open()))
    mine = [r for r in rows if r["planner"] == name]
    greedy = [r for r in rows if r["planner"] == "greedy"]
    assert len(mine) == 2 and [r["burn_cost"] for r in mine] == [r["burn_cost"] for r in greedy]


@pytest.mark.parametrize(
    ("spec", "fragment"),
    [
        ("no_such_module_xyz:f", "cannot import no_such_module_xyz (ModuleNotFoundError"),
        ("my_planners:missing", "my_planners has no 'missing'"),
        ("my_planners:VALUE", "expected a function"),
        ("my_planners:", "expected package.module:function"),
        ("greedi", "did you mean 'greedy'"),
    ],
)
def test_bad_planner_names_are_one_line_errors(plugin, spec, fragment, capsys):
    code = main(["plan", "--scenario", "forest20-c", "--planner", spec])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1


def test_solve_checks_what_a_planner_returns(plugin):
    inst = _instance()
    res = solve(inst, f"{plugin}:nearest_only")
    assert isinstance(res, PlanResult) and check_plan(inst, res.sorties) == []
    with pytest.raises(InputError, match="returned dict, expected a pyroswarm.plan.PlanResult"):
        solve(inst, f"{plugin}:not_a_plan")
    assert solve(inst, "greedy").sorties == get_planner("greedy")(inst).sorties


def test_register_planner_and_builtin_names(plugin):
    import my_planners

    register_planner("mine", my_planners.nearest_only)
    try:
        assert get_planner("mine") is my_planners.nearest_only
    finally:
        from pyroswarm.plan.planners import PLANNERS

        PLANNERS.pop("mine", None)
    with pytest.raises(InputError, match="built-in"):
        register_planner("greedy", my_planners.nearest_only)


def test_entry_point_planner_is_found_by_name(plugin, tmp_path, monkeypatch, capsys):
    """An installed distribution that declares [pyroswarm.planners] nearest = my_planners:nearest_only."""
    dist = tmp_path / "my_planners_pkg-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-planners-pkg\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[pyroswarm.planners]\nnearest = my_planners:nearest_only\nbroken = my_planners:gone\n"
    )
    fn = get_planner("nearest")
    assert fn.__name__ == "nearest_only"
    with pytest.raises(InputError, match=r"planner 'broken' \(entry point my_planners:gone\): cannot load it"):
        get_planner("broken")
    assert main(["plan", "--scenario", "forest20-c", "--planner", "nearest", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["planner"] == "nearest-only"


def test_run_refuses_a_planner_that_returns_no_plan(plugin, tmp_path, capsys):
    code = main(["run", "--scenario", "forest20-c", "--planner", f"{plugin}:not_a_plan", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 3 and f"planner '{plugin}:not_a_plan', slot 0 of forest20-c: returned dict" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_a_solver_failure_is_exit_3_naming_the_slot(tmp_path, capsys):
    from pyroswarm.errors import SolverError
    from pyroswarm.plan.planners import PLANNERS

    def broken(instance, *, time_limit, gap, seed):
        raise SolverError("SCIP returned no solution (status infeasible)")

    register_planner("broken-solver", broken)
    try:
        code = main(["run", "--scenario", "forest20-c", "--planner", "broken-solver", "--out", str(tmp_path / "r")])
    finally:
        PLANNERS.pop("broken-solver", None)
    err = capsys.readouterr().err
    assert code == 3 and "planner 'broken-solver', slot 0 of forest20-c: SCIP returned no solution" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
