"""Convex-NN-S and Convex-NN-SQ: which inputs are convex, saving and loading, prediction."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from pyroswarm.data.features import CHANNELS, N_CHANNELS
from pyroswarm.errors import InputError
from pyroswarm.jsonsafe import dumps

KINDS = ("s", "sq")
STATE = [CHANNELS.index("burning"), CHANNELS.index("burned")]
NOT_STATE = [i for i in range(N_CHANNELS) if i not in STATE]


def split_inputs(kind: str, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(features, convex input) of a model kind. x [B, C, H, W] in `CHANNELS` order, q [B, H, W].

    sq: all channels, convex in q. s: all channels but the fire state, convex in (burning, burned).
    """
    if kind == "sq":
        return x, q[:, None]
    if kind == "s":
        return x[:, NOT_STATE], x[:, STATE]
    raise InputError(f"model kind must be one of {', '.join(KINDS)}, got {kind!r}")


@dataclass
class SpreadModel:
    """A trained predictor: the torch network, its kind and its metadata."""

    kind: str
    net: object  # ConvPICNN
    meta: dict = field(default_factory=dict)

    def predict(self, x: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """Probability of burning at t+1, float32 [B, H, W]."""
        import torch

        if q is None:
            q = np.zeros((x.shape[0], *x.shape[2:]), dtype=np.float32)
        fx, fy = split_inputs(self.kind, x, q)
        with torch.no_grad():
            z, _ = self.net(
                torch.from_numpy(np.ascontiguousarray(fx, dtype=np.float32)),
                torch.from_numpy(np.ascontiguousarray(fy, dtype=np.float32)),
            )
        return z.numpy()

    def save(self, path: str | Path) -> None:
        import torch

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        torch.save(
            {"kind": self.kind, "config": self.net.config(), "state": self.net.state_dict(), "meta": dumps(self.meta)},
            tmp,
        )
        tmp.replace(path)


def default_model_path(kind: str) -> Path:
    return Path(str(resources.files("pyroswarm.predict") / "models" / f"convex_nn_{kind}.pt"))


def load_model(name_or_path: str | Path) -> SpreadModel:
    """`s` or `sq` name the shipped default models; anything else is a path."""
    import torch

    from pyroswarm.predict.picnn import ConvPICNN

    text = str(name_or_path)
    path = default_model_path(text) if text in KINDS else Path(text)
    if not path.exists():
        hint = " (the default models are made by `make models`)" if text in KINDS else ""
        raise InputError(f"model {text}: file {path.name if text in KINDS else path} not found{hint}")
    from pyroswarm.fire.io import check_input_file

    check_input_file(path, "a pyroswarm model")  # a FIFO would block torch.load for ever
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        net = ConvPICNN(**blob["config"])
        net.load_state_dict(blob["state"])
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same user error
        # torch's unpickling errors come with paragraphs of advice about weights_only: the type says enough
        why = type(exc).__name__ if "Unpickl" in type(exc).__name__ else f"{type(exc).__name__}: {exc}"
        raise InputError(
            f"{path}: not a pyroswarm model ({why.splitlines()[0]}; expected a file written by pyroswarm train)"
        ) from None
    net.eval()
    return SpreadModel(blob["kind"], net, json.loads(blob["meta"]))
