"""Shared fixtures: reference runs of the real Cell2Fire binary, bundled instances."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.fire.landscape import bundled_instance_dir

DATA = Path(__file__).parent / "data"
REFERENCE = DATA / "cell2fire-reference"


@pytest.fixture(scope="session")
def reference():
    """name -> dict of the npz arrays of 20 Cell2Fire runs (grids [20, 9, H, W], ignition_cell, ...)."""
    out = {}
    for name in ("Sub20x20", "Sub40x40"):
        with np.load(REFERENCE / f"public_c2f_{name}_cv0_first20.npz") as d:
            out[name] = {k: d[k] for k in d.files}
    return out


@pytest.fixture
def instance_copy(tmp_path):
    """Copy a bundled instance into tmp_path (to corrupt it); returns a function name -> folder."""

    def make(name: str = "Sub20x20", drop: tuple[str, ...] = ()) -> Path:
        dst = tmp_path / name
        shutil.copytree(bundled_instance_dir(name), dst)
        for f in drop:
            (dst / f).unlink()
        return dst

    return make


@pytest.fixture
def headless():
    """render(page, shot, width, height) -> the DOM after scripts ran, with a screenshot at that window
    size, by headless Chromium; the test skips where there is none (.ci/run installs Debian's)."""
    import shutil
    import subprocess
    import tempfile

    browser = next(
        (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
    )
    if browser is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")

    def render(page, shot, width=1280, height=2000) -> str:
        flags = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ]
        with tempfile.TemporaryDirectory() as profile:
            dom = subprocess.run(
                [browser, *flags, f"--user-data-dir={profile}", "--dump-dom", page.as_uri()],
                capture_output=True,
                text=True,
                timeout=120,
            ).stdout
            subprocess.run(
                [
                    browser,
                    *flags,
                    f"--user-data-dir={profile}",
                    f"--window-size={width},{height}",
                    f"--screenshot={shot}",
                    page.as_uri(),
                ],
                capture_output=True,
                timeout=120,
            )
        return dom

    return render
