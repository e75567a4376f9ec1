"""Training data on Scott & Burgan landscapes (`dataset --fuel-system sb40`)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyrothermel")

from pyroswarm.data.dataset import make_dataset  # noqa: E402
from pyroswarm.data.episodes import DataSettings, build_environment, environment_specs  # noqa: E402
from pyroswarm.data.features import LANDSCAPE_CHANNELS, landscape_channels  # noqa: E402
from pyroswarm.errors import InputError  # noqa: E402
from pyroswarm.fire.sb40 import fuel_group  # noqa: E402


def test_sb40_environments_are_scott_and_burgan_landscapes_under_drawn_moisture():
    specs = environment_specs(DataSettings(environments=12, fuel_system="sb40"), seed=5)
    assert all(s.fuel_system == "sb40" and s.landscape == "patchy" for s in specs)
    assert len({s.moisture for s in specs}) > 1  # the moisture scenario is drawn per environment
    for s in specs[:4]:
        lsc, _ = build_environment(s)
        assert lsc.fuel_system == "sb40" and lsc.burnable.any()
        land = landscape_channels(lsc)
        groups = np.array([fuel_group(int(f)) for f in lsc.fuel]).reshape(lsc.rows, lsc.cols)
        for g, name in enumerate(("conifer", "deciduous", "mixedwood", "grass", "slash"), start=1):
            assert (land[LANDSCAPE_CHANNELS.index(name)] == (groups == g)).all(), name


def test_the_fbp_environments_are_unchanged_by_the_option():
    """The shipped data's environments: the same specs with the fuel system left at fbp."""
    a = environment_specs(DataSettings(environments=10), seed=2026)
    b = environment_specs(DataSettings(environments=10, fuel_system="fbp"), seed=2026)
    assert a == b and all(s.fuel_system == "fbp" and s.moisture is None for s in a)


def test_an_sb40_dataset_has_pairs_and_says_how_it_was_made():
    ds = make_dataset(DataSettings(environments=2, fires=3, quench_variants=1, fuel_system="sb40"), seed=1, workers=1)
    assert ds.n_pairs > 0 and ds.meta["settings"]["fuel_system"] == "sb40"
    assert all(s["fuel_system"] == "sb40" for s in ds.meta["specs"])
    with pytest.raises(InputError, match="fuel_system"):
        DataSettings(fuel_system="behave")
