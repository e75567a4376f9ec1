"""The paper's Table 2 metrics, over all cells and over frontier cells (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Confusion:
    """Counts of a binary prediction; add batches with `update`."""

    tp: int = 0
    fp: int = 0
    tn: int = 0
    fn: int = 0
    new_inter: int = 0
    new_union: int = 0

    def update(self, pred: np.ndarray, truth: np.ndarray, mask: np.ndarray | None = None) -> None:
        pred = np.asarray(pred, dtype=bool)
        truth = np.asarray(truth, dtype=bool)
        if mask is not None:
            pred, truth = pred[mask], truth[mask]
        self.tp += int((pred & truth).sum())
        self.fp += int((pred & ~truth).sum())
        self.tn += int((~pred & ~truth).sum())
        self.fn += int((~pred & truth).sum())
        self.new_inter += int((pred & truth).sum())
        self.new_union += int((pred | truth).sum())

    def scores(self, iou: bool = False) -> dict[str, float]:
        def ratio(a, b):
            return float(a / b) if b else 0.0

        out = {
            "sensitivity": ratio(self.tp, self.tp + self.fn),
            "specificity": ratio(self.tn, self.tn + self.fp),
            "precision": ratio(self.tp, self.tp + self.fp),
            "accuracy": ratio(self.tp + self.tn, self.tp + self.tn + self.fp + self.fn),
        }
        if iou:
            out["iou"] = ratio(self.new_inter, self.new_union)
        return out


class Scorer:
    """Scores of a predictor and of persistence (Map_t+1 = Map_t), over all cells and the frontier.

    y0: target at t, y: target at t+1, p: predicted probability at t+1 (threshold 0.5). Frontier cells
    are burnable cells not yet burned at t: did they burn at t+1? Their IoU is that of the newly
    burned cells.
    """

    def __init__(self, threshold: float = 0.5):
        self.threshold = threshold
        self.model_all, self.model_front = Confusion(), Confusion()
        self.pers_all, self.pers_front = Confusion(), Confusion()

    def update(self, p: np.ndarray, y: np.ndarray, y0: np.ndarray, burnable: np.ndarray) -> None:
        pred = np.asarray(p) >= self.threshold
        y, y0 = np.asarray(y) > 0.5, np.asarray(y0) > 0.5
        front = np.asarray(burnable, dtype=bool) & ~y0
        self.model_all.update(pred, y)
        self.model_front.update(pred, y, front)
        self.pers_all.update(y0, y)
        self.pers_front.update(y0, y, front)

    def report(self) -> dict:
        return {
            "all": self.model_all.scores(),
            "frontier": self.model_front.scores(iou=True),
            "persistence": {"all": self.pers_all.scores(), "frontier": self.pers_front.scores(iou=True)},
        }
