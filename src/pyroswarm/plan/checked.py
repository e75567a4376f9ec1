"""What every planner's answer goes through before anything uses it (`plan`, `solve`, `run`, `bench`,
the Gym planner policy): the contract (a `PlanResult` of `Sortie`s with integer indices in range, a
known status, finite numbers), the validator (`check_plan`), our own objective (`score`) and the clock.

A broken answer, or a planner that raises, is one `PlannerError` naming the planner and, in a
mission, the slot and the scenario. The planner's objective is kept as `claimed_objective`; the
result's objective and its parts are re-scored, so no report shows a figure the plan does not earn.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from numbers import Integral, Real

from pyroswarm.errors import InputError, PlannerError, PyroswarmError, SolverError
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Sortie, Status, score
from pyroswarm.plan.validate import check_plan

# A planner overruns its time limit when its call takes longer than this share of the limit plus this
# many seconds: model building, a last incumbent and interpreter start-up are not held against it
OVERRUN_SHARE = 1.1
OVERRUN_GRACE_S = 1.0
# a claimed objective this close to our score (relative, at least 1 in absolute) is the same figure
CLAIM_TOL = 1e-6


def over_time_limit(wall_s: float, time_limit: float) -> bool:
    """Whether a planner call of wall_s seconds overran its time_limit (`OVERRUN_SHARE`, `OVERRUN_GRACE_S`)."""
    return wall_s > OVERRUN_SHARE * time_limit + OVERRUN_GRACE_S


@dataclass(frozen=True)
class Checked:
    """A planner's answer after the checks: the re-scored result, the call's wall-clock seconds, and
    whether it overran the time limit."""

    result: PlanResult
    wall_s: float
    over_time_limit: bool


def planner_label(planner: str | Callable) -> str:
    """The name a planner goes by in messages and reports: a name as given; a function by the name it
    is registered under (the built-ins' included), else as package.module:function."""
    if isinstance(planner, str):
        return planner
    from pyroswarm.plan.planners import PLANNERS

    for name, fn in PLANNERS.items():
        if fn is planner:
            return name
    mod, qual = getattr(planner, "__module__", None), getattr(planner, "__qualname__", None)
    if mod and qual:
        return f"{mod}:{qual}"
    return getattr(planner, "__name__", None) or type(planner).__name__


def rules(name: str, inst: SlotInstance) -> dict:
    """check_plan's keywords for a planner: the plain `mip` is held to its own model (the uniform
    sortie cap instead of the robust chance constraint); every other planner, a plug-in included, to
    the default (the robust chance constraint)."""
    if name == "mip":
        from pyroswarm.plan.planners import plain_mip_cap

        return {"chance": False, "sortie_cap": plain_mip_cap(inst)}
    return {}


def _one_line(text: str) -> str:
    return " ".join(str(text).split()) or "(no message)"


def _real(v) -> bool:
    return type(v) is float or type(v) is int or (isinstance(v, Real) and not isinstance(v, bool))


def _index(v) -> bool:
    return type(v) is int or (isinstance(v, Integral) and not isinstance(v, bool))


def contract_problem(inst: SlotInstance, res) -> str | None:
    """What makes `res` no well-formed PlanResult for `inst` (None if nothing): its type, its status,
    its numbers, each sortie's type and indices."""
    if not isinstance(res, PlanResult):
        return f"returned {type(res).__name__}, expected a pyroswarm.plan.PlanResult"
    if not isinstance(res.status, Status) and res.status not in list(Status):
        return f"status {res.status!r} is none of {', '.join(s.value for s in Status)}"
    if not _real(res.objective) or not math.isfinite(res.objective):
        return f"objective {res.objective!r} is not a finite number"
    for key in ("runtime_s", "gap", "dual_bound"):
        v = getattr(res, key)
        if not (v is None and key != "runtime_s") and not _real(v):
            return f"{key} {v!r} is not a number"
    if not isinstance(res.sorties, list | tuple):
        return f"sorties is a {type(res.sorties).__name__}, expected a list of pyroswarm.plan.Sortie"
    sizes = {
        "drone": (inst.n_drones, "the fleet has drones"),
        "base": (inst.n_bases, "the slot has bases"),
        "cell": (inst.n_cells, "the slot's burning cells are"),
    }
    for k, s in enumerate(res.sorties):
        if not isinstance(s, Sortie):
            return f"sortie {k} is a {type(s).__name__}, expected a pyroswarm.plan.Sortie"
        for key, (n, what) in sizes.items():
            v = getattr(s, key)
            if not _index(v):
                return f"sortie {k}: {key} {v!r} is not an integer index"
            if not 0 <= v < n:
                span = f"{what} 0..{n - 1}" if n else f"{what} none"
                return f"sortie {k}: {key} index {v} is out of range ({span})"
        if not _index(s.order) or s.order < 0:
            return f"sortie {k}: order {s.order!r} is not an integer >= 0"
    return None


def check_result(name: str, inst: SlotInstance, res, *, where: str = "") -> PlanResult:
    """`res` as checked and re-scored: a copy whose objective and parts are `score`'s, the planner's
    objective in claimed_objective. A malformed result or a broken rule is a PlannerError naming the
    planner (and `where`, e.g. ", slot 3 of forest20-a")."""
    problem = contract_problem(inst, res)
    if problem is None:
        sorties = [Sortie(int(s.drone), int(s.base), int(s.cell), int(s.order)) for s in res.sorties]
        bad = check_plan(inst, sorties, **rules(name, inst))
        if bad:
            more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
            problem = f"the plan breaks a rule: {bad[0]}{more}"
    if problem is not None:
        raise PlannerError(f"planner {name!r}{where}: {problem}")
    parts = score(inst, sorties)
    claim = float(res.objective)
    reason = res.reason
    if abs(claim - parts.objective) > CLAIM_TOL * max(1.0, abs(parts.objective)):
        note = f"claimed objective {claim:.6g}, scored {parts.objective:.6g}"
        reason = f"{reason}; {note}" if reason else note
    return replace(
        res,
        status=Status(res.status),
        sorties=sorties,
        objective=parts.objective,
        burn=parts.burn,
        base=parts.base,
        move=parts.move,
        predicted_burn=parts.predicted_burn,
        claimed_objective=claim,
        reason=reason,
    )


def run_checked(
    fn: Callable,
    name: str,
    inst: SlotInstance,
    *,
    time_limit: float,
    gap: float,
    seed: int,
    options: dict | None = None,
    where: str = "",
) -> Checked:
    """Call planner `fn` (called `name`) on `inst` and check what it returns (`check_result`), timed.
    An exception from the planner is a PlannerError naming it and `where`; a SolverError it raises
    keeps its kind under the same prefix, and an InputError (exit 2, e.g. a scenario key the slot's
    numbers trap the solver on) passes as it is, naming what to change. Interrupts pass."""
    from pyroswarm.process import caused_by_interrupt

    t0 = time.perf_counter()
    try:
        res = fn(inst, time_limit=time_limit, gap=gap, seed=seed, **(options or {}))
    except SolverError as exc:
        exc.args = (f"planner {name!r}{where}: {_one_line(exc)}",)
        raise exc.with_traceback(None) from None
    except PyroswarmError:
        raise
    except Exception as exc:
        if isinstance(exc, MemoryError) or caused_by_interrupt(exc):
            raise
        raise PlannerError(f"planner {name!r}{where}: raised {type(exc).__name__}: {_one_line(exc)}") from None
    wall = time.perf_counter() - t0
    return Checked(check_result(name, inst, res, where=where), wall, over_time_limit(wall, time_limit))


def resolve(where: str, planner) -> tuple[Callable, str]:
    """(the planner's function, its label) for a planner given by name (`get_planner`) or as a
    function; anything else is an InputError naming `where`."""
    from pyroswarm import argcheck
    from pyroswarm.plan.planners import get_planner

    if callable(planner) and not isinstance(planner, str):
        return planner, planner_label(planner)
    if not isinstance(planner, str) or not planner.strip():
        raise InputError(
            f"{where}: planner must be a planner name (str), e.g. 'greedy' or "
            f"'package.module:function', or a function (instance, *, time_limit, gap, seed) -> "
            f"PlanResult, got {argcheck.shown(planner)}"
        )
    return get_planner(planner), planner
