"""Animated GIFs of fire-state frames (numpy colouring, written with imageio)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pyroswarm.fire.engine import BURNED, BURNING, NONFUEL, QUENCHED, UNBURNED

# RGB per cell state
STATE_COLOURS = {
    UNBURNED: (120, 170, 90),
    BURNING: (235, 70, 20),
    BURNED: (60, 45, 40),
    QUENCHED: (70, 130, 220),
    NONFUEL: (200, 200, 200),
}


def colour_frames(states: np.ndarray, cell_px: int = 8) -> np.ndarray:
    """uint8 states [T, rows, cols] -> RGB frames uint8 [T, rows * px, cols * px, 3]."""
    lut = np.zeros((256, 3), dtype=np.uint8)
    for state, rgb in STATE_COLOURS.items():
        lut[state] = rgb
    rgb = lut[states]
    return np.repeat(np.repeat(rgb, cell_px, axis=1), cell_px, axis=2)


def write_gif(path: Path, states: np.ndarray, seconds_per_frame: float = 0.5, max_px: int = 480) -> None:
    """Write fire states [T, rows, cols] as an animated GIF (one frame per period, looping)."""
    import imageio.v3 as iio

    rows, cols = states.shape[1:]
    px = max(1, min(16, max_px // max(rows, cols)))
    frames = colour_frames(states, px)
    iio.imwrite(path, frames, extension=".gif", duration=int(seconds_per_frame * 1000), loop=0)
