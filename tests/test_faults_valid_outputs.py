"""What pyroswarm writes is valid whatever happens around it: strict JSON (no NaN or Infinity), a
closed stdout is one line on stderr and exit 2 with the files kept, and printing never depends on
the terminal's or the locale's encoding."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyroswarm.jsonsafe import dumps, finite

RUN_FILES = ("summary.json", "slots.csv", "sorties.csv", "episode.geojson")


def strict(text: str):
    """json.loads that refuses NaN, Infinity and -Infinity, as JSON itself does."""

    def refuse(name: str):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def _numbers(obj):
    """Every number in a parsed JSON value."""
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, int | float) and not isinstance(obj, bool):
        yield obj


def pyroswarm(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pyroswarm", *args], capture_output=True, text=True, timeout=300, **kw)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("valid") / "run"
    done = pyroswarm("run", "--scenario", "forest20-a", "--planner", "greedy", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


# -- strict JSON ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["summary.json", "episode.geojson"])
def test_a_runs_json_files_are_strict_json(run_folder, name):
    data = strict((run_folder / name).read_text())
    assert all(math.isfinite(x) for x in _numbers(data))


def test_the_geojson_coordinates_are_finite_pairs(run_folder):
    data = strict((run_folder / "episode.geojson").read_text())
    assert data["type"] == "FeatureCollection" and data["features"]

    def points(c):
        if c and isinstance(c[0], int | float):
            yield c
        else:
            for x in c:
                yield from points(x)

    for f in data["features"]:
        for p in points(f["geometry"]["coordinates"]):
            assert len(p) == 2 and all(math.isfinite(v) for v in p)


NAN, INF = float("nan"), float("inf")
NESTED = [
    pytest.param(NAN, None, id="nan"),
    pytest.param(INF, None, id="inf"),
    pytest.param(-INF, None, id="-inf"),
    pytest.param(1.5, 1.5, id="finite-float"),
    pytest.param(0, 0, id="int"),
    pytest.param(True, True, id="bool"),
    pytest.param("NaN", "NaN", id="the-string-NaN"),
    pytest.param(None, None, id="none"),
    pytest.param([1.0, NAN, [INF, {"a": -INF}]], [1.0, None, [None, {"a": None}]], id="nested-list"),
    pytest.param(
        {"gap": NAN, "rounds": None, "inner": {"x": (INF, 2)}},
        {"gap": None, "rounds": None, "inner": {"x": [None, 2]}},
        id="nested-dict",
    ),
    pytest.param((NAN, 1), [None, 1], id="tuple"),
    pytest.param(np.float64("nan"), None, id="numpy-float64-nan"),
    pytest.param(np.float32("inf"), None, id="numpy-float32-inf"),
    pytest.param(np.int64(7), 7, id="numpy-int"),
    pytest.param(np.bool_(True), True, id="numpy-bool"),
    pytest.param(np.array([1.0, np.nan, np.inf]), [1.0, None, None], id="numpy-array"),
    pytest.param(np.array([[np.nan], [2.0]]), [[None], [2.0]], id="numpy-2d-array"),
    pytest.param({"cells": np.arange(3)}, {"cells": [0, 1, 2]}, id="numpy-int-array-in-dict"),
]


@pytest.mark.parametrize(("value", "expected"), NESTED)
def test_non_finite_numbers_become_null_everywhere(value, expected):
    text = dumps(value)
    assert strict(text) == expected
    assert "NaN" not in text.replace('"NaN"', "") and "Infinity" not in text


def test_dumps_takes_json_dumps_keywords_and_leaves_the_input_alone():
    data = {"b": [NAN, 1.0], "a": 2}
    text = dumps(data, indent=2, sort_keys=True, allow_nan=True)  # allow_nan is not honoured: always strict
    assert text.splitlines()[1].strip().startswith('"a"') and strict(text) == {"a": 2, "b": [None, 1.0]}
    assert math.isnan(data["b"][0])  # a converted copy was written, not the caller's data changed
    assert finite(data) == {"b": [None, 1.0], "a": 2}


def test_an_object_json_cannot_write_is_still_an_error():
    with pytest.raises(TypeError):
        dumps({"x": object()})


def test_a_run_folder_with_a_missing_value_writes_null(tmp_path):
    """An episode whose summary holds a value that is not available (NaN) gives a summary.json with
    null there, still strict JSON."""
    from pyroswarm.mission.episode import run_episode
    from pyroswarm.report.episode import write_run

    ep = run_episode("forest20-a", "greedy", 0)
    ep.summary["mission_cost"] = float("nan")
    ep.summary["solve_time_s"] = [float("inf")] + ep.summary["solve_time_s"][1:]
    write_run(tmp_path / "run", ep)
    data = strict((tmp_path / "run" / "summary.json").read_text())
    assert data["mission_cost"] is None and data["solve_time_s"][0] is None
    strict((tmp_path / "run" / "episode.geojson").read_text())


def test_a_coordinate_system_that_cannot_map_the_grid_falls_back_to_grid_units():
    """pyproj gives inf for points outside a projection's domain: episode.geojson then uses grid map
    units (and says so) instead of writing coordinates that are not numbers."""
    pytest.importorskip("pyproj")
    from dataclasses import replace

    from pyroswarm.mission.episode import run_episode
    from pyroswarm.report.geo import episode_geojson

    ep = run_episode("forest20-a", "greedy", 0)
    # an orthographic view of the north pole: a grid 1e8 m away is beyond its horizon
    ep.landscape = replace(ep.landscape, crs_text="+proj=ortho +lat_0=90 +lon_0=0 +units=m", xll=1e8, yll=1e8)
    data = strict(dumps(episode_geojson(ep)))
    assert "grid map units" in data["pyroswarm"]["coordinates"]
    base = next(f for f in data["features"] if f["properties"]["kind"] == "base")
    assert base["geometry"]["coordinates"][0] >= 1e8  # map units, east of the grid's corner
    assert all(math.isfinite(x) for x in _numbers(data))


# -- a closed stdout --------------------------------------------------------------------------------
def _closed_stdout(*args: str, env=None) -> subprocess.CompletedProcess:
    """Run pyroswarm with a stdout whose reader has gone (`pyroswarm ... | head -0`)."""
    r, w = os.pipe()
    os.close(r)
    try:
        return subprocess.run(
            [sys.executable, "-m", "pyroswarm", *args],
            stdout=w,
            stderr=subprocess.PIPE,
            text=True,
            timeout=300,
            env=env,
        )
    finally:
        os.close(w)


CLOSED = [
    pytest.param(["run", "--scenario", "forest20-a", "--planner", "greedy"], "run", id="run-table"),
    pytest.param(["plan", "--scenario", "forest20-a", "--planner", "greedy", "--json"], None, id="plan-json"),
    pytest.param(["simulate", "--instance", "Sub20x20", "--hours", "3"], "simulate", id="simulate-lines"),
    pytest.param(["run", "--list"], None, id="run-list"),
]


@pytest.mark.parametrize(("args", "writes"), CLOSED)
def test_a_closed_stdout_is_one_line_and_exit_2_with_the_files_kept(args, writes, tmp_path):
    out = tmp_path / "out"
    if writes:
        args = [*args, "--out", str(out)]
    done = _closed_stdout(*args)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines()[-1] == "pyroswarm: stdout closed"
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr
    if writes == "run":
        assert all((out / f).is_file() for f in RUN_FILES)
        strict((out / "summary.json").read_text())
    elif writes == "simulate":
        assert (out / "simulate.json").is_file() and len(list(out.glob("Grids/Grids1/*.csv"))) == 4


def test_a_broken_pipe_elsewhere_is_not_called_a_closed_stdout(monkeypatch, capsys):
    """A BrokenPipeError from another pipe (a worker's) is an error as any other OSError, not
    'stdout closed'."""
    from pyroswarm import cli

    def broken(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "check_numbers", broken)
    code = cli.main(["plan", "--scenario", "forest20-a", "--planner", "greedy"])
    err = capsys.readouterr().err
    assert code == 2 and "stdout closed" not in err and "Broken pipe" in err


# -- encodings --------------------------------------------------------------------------------------
@pytest.mark.parametrize("encoding", ["cp1252", "ascii", "latin-1"])
def test_printing_never_depends_on_the_streams_encoding(encoding, tmp_path):
    """A path the encoding cannot write (a weather file named with a CJK character), printed on stdout
    and stderr: exit 0, no traceback, the character as a backslash escape."""
    weather = tmp_path / "wx_\u706b.csv"
    shutil.copy(
        Path(__file__).resolve().parent.parent
        / "src"
        / "pyroswarm"
        / "fire"
        / "instances"
        / "Sub20x20"
        / "Weather.csv",
        weather,
    )
    out = tmp_path / "out_\u706b"
    env = {**os.environ, "PYTHONIOENCODING": encoding}
    done = pyroswarm(
        "simulate", "--instance", "Sub20x20", "--hours", "3", "--weather", str(weather), "--out", str(out), env=env
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "wx_\\u706b.csv" in done.stdout and "out_\\u706b" in done.stderr
    assert (out / "simulate.json").is_file()


def test_an_error_message_with_any_character_is_printed(tmp_path):
    """A one-line error naming a path the encoding cannot write is still that one line, exit 2."""
    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    done = pyroswarm(
        "run",
        "--scenario",
        str(tmp_path / "missing_\u706b.toml"),
        "--planner",
        "greedy",
        "--out",
        str(tmp_path / "o"),
        env=env,
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "missing_\\u706b.toml" in done.stderr and len(done.stderr.strip().splitlines()) == 1
