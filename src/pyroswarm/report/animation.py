"""Animated GIFs of fire-state frames (numpy colouring, written with imageio)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pyroswarm.fire.engine import BURNED, BURNING, NONFUEL, QUENCHED, UNBURNED

# RGB per cell state
STATE_COLOURS = {
    UNBURNED: (120, 170, 90),
    BURNING: (235, 70, 20),
    BURNED: (110, 70, 40),  # brown: apart from the white bases and the black text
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


# on a reduced frame, a pixel shows the most urgent state of its block of cells (lowest rank)
_RANK = np.array([3, 0, 2, 1, 4], dtype=np.uint8)  # by state code: burning, quenched, burned, unburned, non-fuel
_BY_RANK = np.argsort(_RANK).astype(np.uint8)


def reduce_states(states: np.ndarray, factor: int) -> np.ndarray:
    """States [T, rows, cols] -> [T, ceil(rows / f), ceil(cols / f)]: each f x f block of cells as its
    most urgent state (a burning cell stays visible however far the frame is reduced)."""
    if factor <= 1:
        return states
    t, rows, cols = states.shape
    r2, c2 = -(-rows // factor), -(-cols // factor)
    ranks = np.full((t, r2 * factor, c2 * factor), _RANK[NONFUEL], dtype=np.uint8)
    ranks[:, :rows, :cols] = _RANK[states]
    blocks = ranks.reshape(t, r2, factor, c2, factor).min(axis=(2, 4))
    return _BY_RANK[blocks]


def fire_window(states: np.ndarray, points: np.ndarray | None = None, margin: int = 5) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1): the rows and columns any frame's fire (burning, burned, quenched) and the
    points [K, 2] (row, col; bases) touch, `margin` cells wider, within the grid."""
    rows, cols = states.shape[1:]
    touched = ((states == BURNING) | (states == BURNED) | (states == QUENCHED)).any(axis=0)
    rr, cc = np.nonzero(touched)
    if points is not None and len(points):
        rr = np.concatenate([rr, np.asarray(points)[:, 0]])
        cc = np.concatenate([cc, np.asarray(points)[:, 1]])
    if rr.size == 0:
        return 0, rows, 0, cols
    return (
        max(0, int(rr.min()) - margin),
        min(rows, int(rr.max()) + margin + 1),
        max(0, int(cc.min()) - margin),
        min(cols, int(cc.max()) + margin + 1),
    )


def frame_scale(rows: int, cols: int, max_px: int, min_px: int = 1) -> tuple[int, int]:
    """(pixels per block, cells per block side): cells drawn min_px..16 pixels wide so the longer side
    fits max_px; past that, blocks of f x f cells drawn min_px wide (`reduce_states`)."""
    side = max(rows, cols)
    if side * min_px <= max_px:
        return max(min_px, min(16, max_px // side)), 1
    return min_px, -(-side * min_px // max_px)


def write_gif(
    path: Path, states: np.ndarray, seconds_per_frame: float = 0.5, max_px: int = 480, period_hours: float = 1.0
) -> None:
    """Write fire states [T, rows, cols] as an animated GIF (one frame per period, looping), each frame
    with its hours after ignition and the colour key (`keyed`); a landscape of more than max_px cells
    a side is reduced (`reduce_states`) to fit."""
    import imageio.v3 as iio

    rows, cols = states.shape[1:]
    px, factor = frame_scale(rows, cols, max_px)
    frames = keyed(colour_frames(reduce_states(states, factor), px), period_hours)
    iio.imwrite(path, frames, extension=".gif", duration=int(seconds_per_frame * 1000), loop=0)


KEY = (
    ("unburned", UNBURNED),
    ("burning", BURNING),
    ("burned out", BURNED),
    ("put out", QUENCHED),
    ("non-fuel", NONFUEL),
)


def keyed(rgb: np.ndarray, period_hours: float = 1.0) -> np.ndarray:
    """Frames [T, H, W, 3] with their time above (hours after ignition: frame k is period k's state)
    and the colour key below, on white (PIL)."""
    from PIL import Image, ImageDraw

    top, bottom = 16, 16
    width = max(rgb.shape[2], 330)  # room for the key
    out = []
    for k, frame in enumerate(rgb):
        im = Image.new("RGB", (width, rgb.shape[1] + top + bottom), (255, 255, 255))
        im.paste(Image.fromarray(frame), (0, top))
        dr = ImageDraw.Draw(im)
        dr.text((2, 2), f"{k * period_hours:g} h after ignition", fill=(0, 0, 0))
        x, y = 2, top + rgb.shape[1] + 3
        for name, state in KEY:
            dr.rectangle([x, y, x + 9, y + 9], fill=STATE_COLOURS[state], outline=(0, 0, 0))
            dr.text((x + 12, y - 1), name, fill=(0, 0, 0))
            x += 14 + int(dr.textlength(name)) + 8
        out.append(np.asarray(im))
    return np.stack(out)


def write_gifs(out_dir: Path, states: np.ndarray) -> None:
    """`Animations/AnimationK.gif` (K from 1) for runs states [B, T, rows, cols] in `out_dir`, a folder
    the caller stages (`simulate --gif`)."""
    anim = Path(out_dir) / "Animations"
    anim.mkdir(parents=True, exist_ok=True)
    for k in range(states.shape[0]):
        write_gif(anim / f"Animation{k + 1}.gif", states[k])
