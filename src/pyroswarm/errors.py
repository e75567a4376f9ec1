"""The error hierarchy. The CLI turns these into one-line messages and exit codes."""

from __future__ import annotations


class PyroswarmError(Exception):
    """Base of every error pyroswarm raises on purpose."""

    exit_code = 1


class InputError(PyroswarmError, ValueError):
    """Bad user input: a malformed file, a wrong key, an impossible value (exit code 2).

    The message names the file (and line) or key, what was expected and what was found.
    """

    exit_code = 2


class SolverError(PyroswarmError, RuntimeError):
    """A solver failed or is missing (exit code 3)."""

    exit_code = 3


class PlannerError(SolverError, InputError):
    """A planner raised, returned something that is not a well-formed PlanResult, or planned against a
    rule of `check_plan` (exit code 3, as a solver's failure). The message names the planner and, in a
    mission, the slot and the scenario. It is an InputError as well: the planner is the caller's."""

    exit_code = 3
