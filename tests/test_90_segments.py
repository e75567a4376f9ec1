"""The safety segments of a slot (`segment_blocked`): the vectorized code against a plain loop over
every base, cell and sample of the same quarter-cell sampling, on random grids."""

from __future__ import annotations

import numpy as np

from pyroswarm.plan.instance import segment_blocked


def _by_hand(base_xy, cell_xy, rc, shape, cs):
    rows, cols = shape
    burning = {(int(r), int(c)) for r, c in rc}
    out = np.zeros((len(cell_xy), len(base_xy)), dtype=bool)
    longest = max(float(np.hypot(*(c - b))) for c in cell_xy for b in base_xy)
    steps = int(np.ceil(longest / (cs / 4.0))) + 1
    for i, (cx, cy) in enumerate(cell_xy):
        for j, (bx, by) in enumerate(base_xy):
            for t in np.linspace(0.0, 1.0, steps):
                c = min(max(int(np.rint((bx + t * (cx - bx)) / cs)), 0), cols - 1)
                r = min(max(int(np.rint((by + t * (cy - by)) / cs)), 0), rows - 1)
                if (r, c) in burning and (r, c) != (int(rc[i][0]), int(rc[i][1])):
                    out[i, j] = True
                    break
    return out


def test_segments_match_a_plain_loop_on_random_grids():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        rows, cols = (int(v) for v in rng.integers(3, 16, size=2))
        burning = rng.random((rows, cols)) < rng.uniform(0.05, 0.4)
        rc = np.argwhere(burning)
        if len(rc) == 0:
            continue
        cs = float(rng.choice([30.0, 100.0, 37.5]))
        cell_xy = np.stack([rc[:, 1], rc[:, 0]], axis=1).astype(float) * cs
        n_bases = int(rng.integers(1, 4))
        brc = np.stack([rng.integers(0, rows, n_bases), rng.integers(0, cols, n_bases)], axis=1)
        base_xy = np.stack([brc[:, 1], brc[:, 0]], axis=1).astype(float) * cs
        got = segment_blocked(base_xy, cell_xy, rc, (rows, cols), cs)
        assert np.array_equal(got, _by_hand(base_xy, cell_xy, rc, (rows, cols), cs))
        checked += int(got.any())
    assert checked > 10  # many grids had blocked paths, not only open ones
