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
