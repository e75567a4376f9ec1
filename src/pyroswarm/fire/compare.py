"""Scores of one set of hourly fire grids against another (e.g. pyroswarm against Cell2Fire)."""

from __future__ import annotations

import numpy as np


def jaccard(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of boolean maps over the last two axes; 1.0 where both are empty."""
    a = np.asarray(a, dtype=bool)
    b = np.asarray(b, dtype=bool)
    inter = (a & b).sum(axis=(-2, -1))
    union = (a | b).sum(axis=(-2, -1))
    return np.where(union > 0, inter / np.maximum(union, 1), 1.0)


def hourly_iou(ours: np.ndarray, ref: np.ndarray) -> dict[str, np.ndarray]:
    """IoU per simulation and hour of the burned area and of each hour's newly burned cells.

    ours, ref :: bool [sim, hour, rows, cols], hour 0 = ignition. Returns arrays [sim, hour - 1] for
    hours 1..H under keys "burned" and "new".
    """
    burned = jaccard(ours[:, 1:], ref[:, 1:])
    new = jaccard(ours[:, 1:] & ~ours[:, :-1], ref[:, 1:] & ~ref[:, :-1])
    return {"burned": burned, "new": new}
