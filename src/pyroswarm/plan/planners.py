"""The planner registry: `mip`, `mip-ccro`, `benders`, `ga`, `greedy`, `greedy-threat`, `none`, `rollout`
and `clairvoyant` (names as the CLI takes them; the last two are references that need the mission).

Every planner is a function (instance, time_limit, gap, seed) -> PlanResult.
"""

from __future__ import annotations

import difflib
import importlib.util
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from pyroswarm.errors import InputError
from pyroswarm.plan.feasibility import greedy_pairs, nothing_to_do, polished_start
from pyroswarm.plan.instance import SlotInstance
from pyroswarm.plan.result import PlanResult, Status, order_sorties
from pyroswarm.plan.threat import plan_greedy_threat


class Planner(Protocol):
    """What a planner is: a function of the slot instance, keyword-only limits, and a PlanResult."""

    def __call__(self, instance: SlotInstance, *, time_limit: float, gap: float, seed: int) -> PlanResult: ...


PlannerFn = Planner | Callable[..., PlanResult]


def plan_none(inst: SlotInstance, time_limit: float = 0.0, gap: float = 0.0, seed: int = 0) -> PlanResult:
    """No drones fly (the counterfactual)."""
    t0 = time.perf_counter()
    return PlanResult.from_plan(
        "none",
        Status.NOTHING_TO_DO if inst.n_cells == 0 else Status.HEURISTIC,
        inst,
        [],
        runtime_s=time.perf_counter() - t0,
        reason="no drones by design",
    )


def plain_mip_cap(inst: SlotInstance) -> int:
    """The plain MIP's uniform sortie cap per drone per slot: floor(slot / worst-case sortie time), the
    worst case being the longest usable round trip plus the largest robust delivery time
    mu_i + kappa sigma_i (the same risk level as MIP+CCRO, so the two are compared at equal safety)."""
    usable = inst.usable()
    if not usable.any():
        return 0
    d = inst.dist_m[:, inst.drone_base][usable].max()
    tau = (inst.mu + inst.kappa * np.sqrt(np.diag(inst.sigma))).max()
    return int(np.floor(inst.slot_minutes / (2.0 * d / inst.speed_m_per_min + tau)))


# When engine runs check the model's plan (mip-ccro's check; rollout's and clairvoyant's candidates), the
# model is solved to CHECKED_GAP within CHECKED_SHARE of the slot's time limit: its objective is an
# estimate that the runs then correct, and proving a tighter gap on it changed almost no plan
CHECKED_SHARE = 0.2
CHECKED_GAP = 0.01


def checked_budget(time_limit: float, gap: float) -> tuple[float, float]:
    """(time limit, gap) of the model's solve when engine runs check its plan."""
    return CHECKED_SHARE * time_limit, max(gap, CHECKED_GAP)


def plan_mip_ccro(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """MIP+CCRO: the slot model with the robust chance constraint (C6 via Proposition 1), SCIP. Inside
    a mission with the default objective (a `SlotInstance.context` whose `check_samples` > 0), the
    model's plan is then checked by engine runs of the rest of the mission against greedy's plan, its
    own plan without its least valuable cells, and no sorties (`pyroswarm.mission.rollout.check`); the
    model's plan is kept unless one of them costs less; the model is then solved within
    `checked_budget`. `solve_mip_ccro` is the model alone."""
    t0 = time.perf_counter()
    ctx = inst.context
    samples = getattr(ctx, "check_samples", 0) if ctx is not None else 0
    res = solve_mip_ccro(inst, *(checked_budget(time_limit, gap) if samples > 0 else (time_limit, gap)), seed=seed)
    flown = (Status.OPTIMAL, Status.TIME_LIMIT, Status.FEASIBLE, Status.HEURISTIC)
    if samples <= 0 or inst.n_cells == 0 or res.status not in flown:
        return res
    # the slot's time limit bounds the check too: past it no further draw starts (a big fire's runs are slow)
    plan, won, costs = ctx.check(inst, res.sorties, seed=seed, samples=samples, deadline=t0 + time_limit)
    if won == "mip-ccro":
        res.runtime_s = time.perf_counter() - t0
        if costs:
            kept = f"kept over {len(costs) - 1} engine-checked alternatives"
            res.reason = f"{res.reason}; {kept}" if res.reason else kept
        return res
    return PlanResult.from_plan(
        "mip-ccro",
        Status.HEURISTIC,
        inst,
        plan,
        runtime_s=time.perf_counter() - t0,
        reason=f"engine check: {won} ({costs[won]:.1f}) over the model's plan "
        f"({costs['mip-ccro']:.1f}), mean of {samples} runs",
    )


def solve_mip_ccro(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """The MIP+CCRO model's own plan (no engine check)."""
    from pyroswarm.plan.scip import solve_slot

    t0 = time.perf_counter()
    empty = nothing_to_do("mip-ccro", inst, "", t0)
    if empty is not None:
        return empty
    start = polished_start(inst, time_limit=0.25 * time_limit)
    res = solve_slot(
        inst,
        "mip-ccro",
        chance=True,
        time_limit=max(0.01, time_limit - (time.perf_counter() - t0)),
        gap=gap,
        seed=seed,
        start=start,
    )
    res.runtime_s = time.perf_counter() - t0
    return res


def plan_mip(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """Plain MIP: C6 replaced by a uniform cap on sorties per drone (`plain_mip_cap`), SCIP."""
    from pyroswarm.plan.scip import solve_slot

    t0 = time.perf_counter()
    return nothing_to_do("mip", inst, "", t0) or solve_slot(
        inst, "mip", chance=False, sortie_cap=plain_mip_cap(inst), time_limit=time_limit, gap=gap, seed=seed
    )


def plan_greedy(inst: SlotInstance, time_limit: float = 0.0, gap: float = 0.0, seed: int = 0) -> PlanResult:
    """Nearest reachable burning cell first, whole cells only: cells in increasing distance from the
    nearest base that can reach them; each gets its ceil(g) drops from the nearest drones that can
    still fit one more sortie (battery and robust slot time), or, if too few can, none."""
    t0 = time.perf_counter()
    empty = nothing_to_do("greedy", inst, "", t0)
    if empty is not None:
        return empty
    return PlanResult.from_plan(
        "greedy", Status.HEURISTIC, inst, order_sorties(inst, greedy_pairs(inst)), runtime_s=time.perf_counter() - t0
    )


def plan_ga(
    inst: SlotInstance,
    time_limit: float = 5.0,
    gap: float = 0.0,
    seed: int = 0,
    *,
    generations: int = 200,
    population: int = 40,
) -> PlanResult:
    """The genetic-algorithm baseline (`pyroswarm.plan.ga`): a wall-clock budget or `generations`,
    whichever ends first."""
    from pyroswarm.plan.ga import plan_ga as run

    return run(inst, time_limit=time_limit, seed=seed, generations=generations, population=population)


def plan_rollout(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """The reference: candidate plans scored by Monte Carlo runs of the engine to the horizon
    (`pyroswarm.mission.rollout`; it needs the mission behind the slot, `SlotInstance.context`)."""
    from pyroswarm.mission.rollout import plan_rollout as run

    return run(inst, time_limit=time_limit, gap=gap, seed=seed)


def plan_clairvoyant(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """Not a real planner: a reference that flies clones of the episode with its own future draws
    (`pyroswarm.mission.clairvoyant`; it needs the mission behind the slot, `SlotInstance.context`)."""
    from pyroswarm.mission.clairvoyant import plan_clairvoyant as run

    return run(inst, time_limit=time_limit, gap=gap, seed=seed)


def plan_benders(inst: SlotInstance, time_limit: float = 30.0, gap: float = 1e-3, seed: int = 0) -> PlanResult:
    """MIP+CCRO by Benders decomposition over base activation (`pyroswarm.plan.benders`)."""
    from pyroswarm.plan.benders import plan_benders as run

    return run(inst, time_limit=time_limit, gap=gap, seed=seed)


PLANNERS: dict[str, PlannerFn] = {
    "mip": plan_mip,
    "mip-ccro": plan_mip_ccro,
    "benders": plan_benders,
    "ga": plan_ga,
    "greedy": plan_greedy,
    "greedy-threat": plan_greedy_threat,
    "none": plan_none,
    "rollout": plan_rollout,
    "clairvoyant": plan_clairvoyant,
}
_BUILTIN = frozenset(PLANNERS)


# built-in planners that need an optional extra: name -> (module, what it is, the extra)
EXTRAS = {"ga": ("pygad", "PyGAD", "ga")}
ENTRY_POINT_GROUP = "pyroswarm.planners"


def register_planner(name: str, fn: PlannerFn) -> None:
    """Make `fn` a planner called `name` in this process (for `get_planner`, `solve`, episodes). A
    built-in name cannot be taken. Planners for the command line come from a module path or an
    installed entry point (`get_planner`)."""
    if name in _BUILTIN:
        raise InputError(f"planner name {name!r} is a built-in planner's")
    if not callable(fn):
        raise InputError(
            f"planner {name!r}: expected a function (instance, *, time_limit, gap, seed) -> "
            f"PlanResult, got {type(fn).__name__}"
        )
    PLANNERS[name] = fn


def get_planner(name: str) -> PlannerFn:
    """The planner called `name`: a built-in (`PLANNERS`), one registered with `register_planner`, a
    function given as "package.module:function" (imported now), or one an installed package declares
    in the entry-point group "pyroswarm.planners" (docs/plan.md, "Your own planner")."""
    from pyroswarm import argcheck

    argcheck.planner_name("get_planner", name)
    if name in PLANNERS:
        extra = EXTRAS.get(name)
        if extra is not None and importlib.util.find_spec(extra[0]) is None:
            raise InputError(
                f"planner {name!r} needs {extra[1]}, which is not installed: pip install 'pyroswarm[{extra[2]}]'"
            )
        return PLANNERS[name]
    if ":" in name:
        return _from_path(name)
    found = _entry_points().get(name)
    if found is not None:
        try:
            fn = found.load()
        except Exception as exc:  # a broken plug-in: say which and why, in one line
            raise InputError(
                f"planner {name!r} (entry point {found.value}): cannot load it ({type(exc).__name__}: {exc})"
            ) from None
        return _checked(name, fn)
    known = list(PLANNERS) + sorted(_entry_points())
    close = difflib.get_close_matches(name, known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise InputError(f"unknown planner {name!r} (known: {', '.join(known)}; or give package.module:function){hint}")


def _from_path(spec: str) -> PlannerFn:
    import importlib

    module, _, attr = spec.partition(":")
    if not module or not attr:
        raise InputError(f"planner {spec!r}: expected package.module:function")
    try:
        mod = importlib.import_module(module)
    except Exception as exc:
        raise InputError(f"planner {spec!r}: cannot import {module} ({type(exc).__name__}: {exc})") from None
    fn = mod
    for part in attr.split("."):
        if not hasattr(fn, part):
            raise InputError(f"planner {spec!r}: {module} has no {attr!r}")
        fn = getattr(fn, part)
    return _checked(spec, fn)


def _checked(name: str, fn) -> PlannerFn:
    if not callable(fn):
        raise InputError(
            f"planner {name!r}: expected a function (instance, *, time_limit, gap, seed) -> "
            f"PlanResult, got {type(fn).__name__}"
        )
    return fn


def _entry_points() -> dict:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in _BUILTIN}


def solve(
    instance: SlotInstance,
    planner: str | PlannerFn = "mip-ccro",
    *,
    time_limit: float = 30.0,
    gap: float = 1e-3,
    seed: int = 0,
) -> PlanResult:
    """Plan one slot with a planner given by name (`get_planner`) or as a function. The result is
    checked and re-scored (`pyroswarm.plan.checked`): a planner that raises, returns anything but a
    well-formed PlanResult or breaks a rule of `check_plan` is a PlannerError naming it. time_limit:
    seconds, finite, > 0; gap: relative, in [0, 1); seed: an int in 0..2**32-1. A bad argument is an
    InputError."""
    from pyroswarm import argcheck

    if not isinstance(instance, SlotInstance):
        raise InputError(f"solve: instance must be a pyroswarm.plan.SlotInstance, got {argcheck.shown(instance)}")
    if not isinstance(planner, str) and not callable(planner):
        raise InputError(
            "solve: planner must be a planner name (str) or a function (instance, *, time_limit, gap, "
            f"seed) -> PlanResult, got {argcheck.shown(planner)}"
        )
    time_limit = argcheck.time_limit("solve", time_limit)
    gap = argcheck.gap("solve", gap)
    seed = argcheck.seed("solve", seed)
    from pyroswarm.plan.checked import planner_label, run_checked

    fn = get_planner(planner) if isinstance(planner, str) else planner
    return run_checked(fn, planner_label(planner), instance, time_limit=time_limit, gap=gap, seed=seed).result
