"""Checks of the Python API's arguments, at the public functions (`solve`, `run_episode`, `MissionEnv`,
`FireSwarm-v0`): a bad value is an InputError of one sentence naming the function and argument, what
was expected and what was given, before any work starts, instead of a TypeError from deep inside or
a value quietly taken (a NaN time limit).
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path
from typing import Any

from pyroswarm.errors import InputError

SEED_MAX = 2**32 - 1  # as the CLI's --seed (numpy's SeedSequence takes any size; SCIP's seed 32 bits)
TIME_LIMIT_MAX = 1e7  # seconds, as the CLI's --time-limit


def shown(value: Any) -> str:
    """The value given, short: its repr (cut at 60 characters) and, where that does not say it, its type."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    if isinstance(value, bool | int | float | str | type(None)):
        return text
    return f"{text} ({type(value).__name__})"


def _fail(where: str, name: str, expected: str, value: Any) -> InputError:
    return InputError(f"{where}: {name} must be {expected}, got {shown(value)}")


def integer(where: str, name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """value as an int in lo..hi (hi None: no upper bound); a bool is not an integer here."""
    expected = f"an integer in {lo}..{hi}" if hi is not None else f"an integer >= {lo}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _fail(where, name, expected, value)
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        raise _fail(where, name, expected, value)
    return v


def seed(where: str, value: Any, name: str = "seed", allow_none: bool = False) -> int | None:
    """A seed: an int in 0..2**32-1 (or None where allowed)."""
    if value is None and allow_none:
        return None
    try:
        return integer(where, name, value, 0, SEED_MAX)
    except InputError:
        extra = " or None" if allow_none else ""
        raise _fail(where, name, f"an integer in 0..{SEED_MAX}{extra}", value) from None


def number(
    where: str, name: str, value: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False
) -> float:
    """value as a finite float in the range from lo to hi (either end open)."""
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"
    expected = f"a finite number in {left}{lo:g}, {hi:g}{right}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(where, name, expected, value)
    v = float(value)
    if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi):
        raise _fail(where, name, expected, value)
    return v


def time_limit(where: str, value: Any) -> float:
    """A solver time limit in seconds: finite, > 0, at most 1e7."""
    return number(where, "time_limit", value, 0.0, TIME_LIMIT_MAX, lo_open=True)


def gap(where: str, value: Any) -> float:
    """A relative optimality gap in [0, 1): a gap of 1 or more proves nothing."""
    return number(where, "gap", value, 0.0, 1.0, hi_open=True)


def scenario(where: str, value: Any, also: tuple[type, ...] = (), also_text: str = ""):
    """A scenario: a bundled name or a TOML file (str or Path, loaded here) or a loaded Scenario, or
    one of `also` (described by `also_text`)."""
    from pyroswarm.config import Scenario, load_scenario

    if isinstance(value, Scenario) or (also and isinstance(value, also)):
        return value
    if isinstance(value, str | Path):
        if not str(value).strip():
            raise _fail(where, "scenario", "a scenario name or TOML file", value)
        return load_scenario(value)
    kinds = f", a Scenario{also_text}" if also_text else " or a Scenario"
    raise _fail(where, "scenario", f"a scenario name or TOML file (str or Path){kinds}", value)


def planner_name(where: str, value: Any) -> str:
    """A planner's name: a non-empty str."""
    if not isinstance(value, str) or not value.strip():
        raise _fail(where, "planner", "a planner name (str), e.g. 'greedy' or 'package.module:function'", value)
    return value


def surrogate(where: str, value: Any):
    """The predictor surrogate: "default" (the bundled one), None (no predictor) or a ConvexSurrogate."""
    from pyroswarm.predict.export import ConvexSurrogate

    if value is None or isinstance(value, ConvexSurrogate) or (isinstance(value, str) and value == "default"):
        return value
    raise _fail(where, "surrogate", "'default', None or a pyroswarm.predict.export.ConvexSurrogate", value)


def one_of(where: str, name: str, value: Any, options: tuple) -> Any:
    """value, one of `options`."""
    if not isinstance(value, str | type(None) | int) or value not in options:
        raise _fail(where, name, "one of " + ", ".join(repr(o) for o in options), value)
    return value


def callable_or_none(where: str, name: str, value: Any) -> Any:
    if value is not None and not callable(value):
        raise _fail(where, name, "a function or None", value)
    return value


def options(where: str, value: Any) -> dict:
    """Keyword arguments for a planner: None or a dict with str keys."""
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise _fail(where, "options", "a dict of keyword arguments (str keys) or None", value)
    return value
