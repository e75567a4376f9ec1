"""Plan: one slot's drone assignment (MIP, MIP+CCRO, Benders, GA, greedy), one contract, one validator.

Never imports torch: the predictor arrives as a numpy LP epigraph (`pyroswarm.predict.export`).

The public face::

    from pyroswarm.plan import solve, get_planner, check_plan
    result = solve(instance, "mip-ccro", time_limit=10)      # a PlanResult
    problems = check_plan(instance, result.sorties)          # [] when the plan is valid

Your own planner is a function (instance, *, time_limit, gap, seed) -> PlanResult (the `Planner`
protocol), named on the command line as package.module:function or installed under the entry-point
group "pyroswarm.planners" (docs/plan.md, "Your own planner").
"""

from pyroswarm.plan.instance import DeliveryModel, SlotInstance, Weights, build_instance
from pyroswarm.plan.planners import PLANNERS, Planner, get_planner, register_planner, solve
from pyroswarm.plan.result import PlanResult, Sortie, Status, order_sorties
from pyroswarm.plan.validate import check_plan


def build_model(instance: SlotInstance, *, chance: bool = True, sortie_cap: int | None = None):
    """The slot's MIP (MIP+CCRO's by default) as an unsolved PySCIPOpt model (`pyroswarm.plan.scip.
    build_model`): `model.optimize()` it, or `model.writeProblem("slot.cip")` for another solver."""
    from pyroswarm.plan.scip import build_model as build

    return build(instance, chance=chance, sortie_cap=sortie_cap)


__all__ = [
    "PLANNERS",
    "DeliveryModel",
    "PlanResult",
    "Planner",
    "SlotInstance",
    "Sortie",
    "Status",
    "Weights",
    "build_instance",
    "build_model",
    "check_plan",
    "get_planner",
    "order_sorties",
    "register_planner",
    "solve",
]
