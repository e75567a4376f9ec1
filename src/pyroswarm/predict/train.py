"""Training and evaluation of the spread predictors (PyTorch on the CPU)."""

from __future__ import annotations

import copy
import time
from collections.abc import Callable

import numpy as np

from pyroswarm.data.dataset import Dataset, batches
from pyroswarm.data.features import CHANNELS
from pyroswarm.predict.metrics import Scorer
from pyroswarm.predict.model import KINDS, SpreadModel, split_inputs

BURNABLE = CHANNELS.index("burnable")


def loss_fn(s, y):
    """Calibrated loss on the last pre-activation s (the prediction is z = relu(s)).

    A burning target pulls s to 1 from either side; a non-burning one pushes s down only while s > 0,
    since any s <= 0 already predicts 0. For inputs whose target is 1 with probability pi, the minimum
    is s = pi, so z is a probability, and sum value x z an expected burn cost.
    """
    import torch

    return (y * (s - 1.0) ** 2 + (1.0 - y) * torch.relu(s) ** 2).mean()


def _split_envs(n: int) -> tuple[list[int], list[int]]:
    """Every 8th environment validates (at least one); the rest train."""
    val = list(range(0, n, 8)) if n > 1 else []
    train = [i for i in range(n) if i not in val] or list(range(n))
    return train, val or train


def train_model(
    ds: Dataset,
    kind: str,
    seed: int,
    *,
    max_epochs: int = 30,
    patience: int = 4,
    batch_size: int = 64,
    lr: float = 2e-3,
    time_budget_s: float = 540.0,
    hidden_u: int = 32,
    hidden_z: int = 4,
    layers: int = 2,
    on_epoch: Callable[[int, float, float], None] | None = None,
) -> SpreadModel:
    """Train Convex-NN-`kind` on `ds`, seeded, with early stopping on the validation environments."""
    import torch

    from pyroswarm.predict.picnn import ConvPICNN

    if kind not in KINDS:
        raise ValueError(kind)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    train_idx, val_idx = _split_envs(len(ds.envs))
    train_ds, val_ds = ds.subset(train_idx), ds.subset(val_idx)
    quenched = kind == "sq"
    x0, q0, *_ = next(batches(train_ds, 1, quenched=quenched))
    fx, fy = split_inputs(kind, x0, q0)
    net = ConvPICNN(fx.shape[1], fy.shape[1], hidden_u=hidden_u, hidden_z=hidden_z, layers=layers)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    best, best_val, bad = copy.deepcopy(net.state_dict()), float("inf"), 0
    t0 = time.perf_counter()
    epochs = 0
    for epoch in range(max_epochs):
        net.train()
        total, count = 0.0, 0
        for x, q, y, _, _ in batches(train_ds, batch_size, rng, augment=True, quenched=quenched):
            fx, fy = split_inputs(kind, x, q)
            _, s = net(torch.from_numpy(fx), torch.from_numpy(fy))
            loss = loss_fn(s, torch.from_numpy(y))
            opt.zero_grad()
            loss.backward()
            opt.step()
            net.project()
            total += loss.item() * len(y)
            count += len(y)
        val = evaluate_loss(net, kind, val_ds)
        epochs = epoch + 1
        if on_epoch:
            on_epoch(epochs, total / max(count, 1), val)
        if val < best_val - 1e-6:
            best, best_val, bad = copy.deepcopy(net.state_dict()), val, 0
        else:
            bad += 1
        if bad >= patience or time.perf_counter() - t0 > time_budget_s:
            break
    net.load_state_dict(best)
    net.eval()
    model = SpreadModel(kind, net, {})
    model.meta = {
        "kind": kind,
        "seed": seed,
        "epochs": epochs,
        "train_seconds": round(time.perf_counter() - t0, 1),
        "val_loss": best_val,
        "train_envs": len(train_idx),
        "val_envs": len(val_idx),
        "dataset": {k: ds.meta.get(k) for k in ("seed", "pairs", "environments", "settings")},
        "channels": list(CHANNELS),
        "validation": evaluate(model, val_ds),
    }
    return model


def evaluate_loss(net, kind: str, ds: Dataset) -> float:
    import torch

    net.eval()
    total, count = 0.0, 0
    with torch.no_grad():
        for x, q, y, _, _ in batches(ds, 64, quenched=kind == "sq"):
            fx, fy = split_inputs(kind, x, q)
            _, s = net(torch.from_numpy(fx), torch.from_numpy(fy))
            total += float(loss_fn(s, torch.from_numpy(y))) * len(y)
            count += len(y)
    return total / max(count, 1)


def evaluate(model: SpreadModel, ds: Dataset, quenched: bool | None = None) -> dict:
    """Table 2 scores (see `Scorer.report`) plus, with quenching, the burn cost error.

    quenched: None = the pairs the model was made for (S: unquenched only; SQ: all)."""
    if quenched is None:
        quenched = model.kind == "sq"
    sc = Scorer()
    cost_err, cost_true = [], []
    for x, q, y, y0, v in batches(ds, 64, quenched=quenched):
        p = model.predict(x, q)
        sc.update(p, y, y0, x[:, BURNABLE] > 0.5)
        cost_err.append((p * v).sum(axis=(1, 2)) - (y * v).sum(axis=(1, 2)))
        cost_true.append((y * v).sum(axis=(1, 2)))
    out = sc.report()
    if cost_err:
        err = np.concatenate(cost_err)
        true = np.concatenate(cost_true)
        out["burn_cost"] = {
            "mean_abs_error": float(np.abs(err).mean()),
            "mean_error": float(err.mean()),
            "mean_true": float(true.mean()),
            "mean_abs_relative_error": float((np.abs(err) / np.maximum(true, 1)).mean()),
        }
    return out
