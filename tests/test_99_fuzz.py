"""Property tests (hypothesis) of the input boundary: whatever a scenario file or an input file holds,
the readers either return a value that satisfies the model's rules or raise a one-line InputError that
names the file; no other exception gets out. Runs are derandomized: the same examples every time."""

from __future__ import annotations

import math
import shutil
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pyroswarm.config import SECTIONS, load_scenario, scenario_toml, toml_text
from pyroswarm.errors import InputError

FUZZ = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**40), max_value=2**40),
    st.text(max_size=6),
    st.booleans(),
    st.lists(st.integers(min_value=-3, max_value=500), max_size=3),
)


def key_values(section: str):
    """Some keys of the section, each either a plausible value (near its range) or anything."""
    options = {}
    for f in fields(SECTIONS[section]):
        kind, hi = f.metadata["kind"], f.metadata["hi"] or 10
        if kind == "bases":
            continue
        near = (
            st.floats(min_value=-10.0, max_value=2.0 * hi)
            if kind in ("float", "float?")
            else st.integers(min_value=-2, max_value=int(2 * hi))
            if kind == "int"
            else st.just(f.default)
        )
        options[f.name] = st.one_of(near, ANY_VALUE)
    return st.fixed_dictionaries({}, optional=options)


BASE = st.fixed_dictionaries(
    {
        "name": st.sampled_from(["A", "B", "A "]),
        "row": st.integers(-1, 25),
        "col": st.integers(-1, 25),
        "drones": st.integers(-1, 12),
    }
)
GOOD_BASES = [{"name": "NW", "row": 0, "col": 0, "drones": 6}, {"name": "SE", "row": 19, "col": 19, "drones": 6}]


def scenario_values():
    """(edits per section, bases) on top of forest20-a."""
    edits = st.sets(st.sampled_from(list(SECTIONS)), max_size=3).flatmap(
        lambda secs: st.fixed_dictionaries({s: key_values(s) for s in secs})
    )
    return st.tuples(edits, st.one_of(st.just(GOOD_BASES), st.lists(BASE, max_size=3)))


def check_ranges(scn) -> None:
    """A loaded scenario obeys its own model: every number finite and in its key's range."""
    for section in SECTIONS:
        sec = scn.section(section)
        for f in fields(sec):
            v = getattr(sec, f.name)
            m = f.metadata
            if m["kind"] in ("int", "float", "float?") and v is not None:
                assert math.isfinite(v), (section, f.name, v)
                if m["lo"] is not None:
                    assert m["lo"] <= v <= m["hi"], (section, f.name, v)
    names = [b.name for b in scn.bases]
    assert len(set(names)) == len(names) and scn.bases
    assert all(b.row >= 0 and b.col >= 0 and 0 <= b.drones <= 10000 for b in scn.bases)


@FUZZ
@given(scenario_values())
def test_any_scenario_file_loads_valid_or_fails_in_one_line(tmp_path_factory, case):
    edits, bases = case
    values = load_scenario("forest20-a").values()
    values["fleet"].pop("bases")
    values["landscape"] = {"instance": "Sub20x20"}
    for s, kv in edits.items():
        values[s].update(kv)
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    path.write_text(toml_text(values, bases, "fuzz"))
    try:
        scn = load_scenario(path)
    except InputError as exc:
        msg = str(exc)
        assert "\n" not in msg and str(path) in msg, msg
        return
    check_ranges(scn)
    again = path.with_name("again.toml")
    again.write_text(scenario_toml(scn))
    assert load_scenario(again) == scn


NOISE = st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode))


@pytest.mark.parametrize(
    "victim", ["Forest.asc", "Data.csv", "elevation.asc", "fbp_lookup_table.csv", "Weathers/Weather1.csv"]
)
@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_any_instance_file_loads_or_fails_in_one_line(tmp_path_factory, victim, data):
    """A bundled instance with one file replaced by noise, or cut, or with noise spliced in."""
    from pyroswarm.fire.landscape import bundled_instance_dir, load_instance
    from pyroswarm.fire.weather import read_weather

    folder = tmp_path_factory.mktemp("inst") / "Sub20x20"
    shutil.copytree(bundled_instance_dir("Sub20x20"), folder)
    target = folder / victim
    original = target.read_bytes()
    how = data.draw(st.sampled_from(["noise", "cut", "splice"]))
    noise = data.draw(NOISE)
    if how == "noise":
        target.write_bytes(noise)
    elif how == "cut":
        target.write_bytes(original[: data.draw(st.integers(0, len(original)))])
    else:
        at = data.draw(st.integers(0, len(original)))
        target.write_bytes(original[:at] + noise + original[at:])
    try:
        if victim.startswith("Weathers"):
            w = read_weather(target)
            assert np.isfinite(w.ws_kmh).all() and np.isfinite(w.ffmc).all()
        else:
            lsc = load_instance(folder)
            assert lsc.rows > 0 and lsc.cols > 0 and np.isfinite(lsc.elev_m).all()
    except InputError as exc:
        assert "\n" not in str(exc), str(exc)


@FUZZ
@given(NOISE)
def test_any_runs_csv_or_npz_fails_in_one_line(tmp_path_factory, noise):
    from pyroswarm.data.dataset import load_dataset
    from pyroswarm.fire import load_instance
    from pyroswarm.fire.runs import read_runs_csv
    from pyroswarm.predict.export import ConvexSurrogate

    folder = tmp_path_factory.mktemp("files")
    runs = folder / "runs.csv"
    runs.write_bytes(b"ignition,weather\n" + noise)
    try:
        specs = read_runs_csv(runs, load_instance("Sub20x20"), 0)
        assert all(1 <= s.ignition <= 400 and 0 <= s.seed < 2**32 for s in specs)
    except InputError as exc:
        assert "\n" not in str(exc) and "runs.csv" in str(exc), str(exc)
    for name, load in (("d.npz", load_dataset), ("s.npz", ConvexSurrogate.load)):
        p = folder / name
        p.write_bytes(noise)
        with pytest.raises(InputError) as exc:
            load(p)
        assert "\n" not in str(exc.value) and name in str(exc.value)
