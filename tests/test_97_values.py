"""Values at risk: `landscape.values` grids, a generated landscape's communities, and what counts them
(burn_cost, summary.json's value_lost, episodes.csv, the run report, the planner's objective), and the
`values:N[:SEED]` suite."""

from __future__ import annotations

import csv
import json
import math
import os

import numpy as np
import pytest

from pyroswarm.cli import main
from pyroswarm.config import load_scenario, scenario_toml, toml_text
from pyroswarm.errors import InputError
from pyroswarm.fire.engine import BURNED, BURNING, QUENCHED
from pyroswarm.fire.generate import COMMUNITY_MIN_DISTANCE
from pyroswarm.mission.episode import run_episode
from pyroswarm.mission.world import build_world

N = 30  # rows and cols of the test landscapes


def asc_text(v: np.ndarray, nodata: float | None = -9999.0) -> str:
    head = f"ncols {v.shape[1]}\nnrows {v.shape[0]}\nxllcorner 0\nyllcorner 0\ncellsize 100\n"
    if nodata is not None:
        head += f"NODATA_value {nodata:g}\n"
    return head + "\n".join(" ".join(repr(float(x)) for x in row) for row in v) + "\n"


def scenario_values(
    values: str | None = None,
    *,
    nonfuel: float = 0.0,
    seed: int = 0,
    communities: int = 0,
    ignition=((6, 8), (23, 8)),
    base=(15, 24),
    drones: int = 2,
    horizon: int = 3,
    ws: float = 10.0,
    **land,
) -> tuple[dict, list[dict]]:
    """A generated 30x30 scenario as (values, bases) for toml_text: two fires on the west side, wind from
    the west, one base east of both."""
    landscape = {
        "generator": "patchy",
        "rows": N,
        "cols": N,
        "fuel_types": ["C-2"],
        "nonfuel_fraction": nonfuel,
        "seed": seed,
        **land,
    }
    if values is not None:
        landscape["values"] = values
    if communities:
        landscape["communities"] = communities
    return (
        {
            "": {"name": "valued", "detection_delay_minutes": 120, "horizon_slots": horizon},
            "landscape": landscape,
            "weather": {"ws_kmh": ws, "wd_deg": 270.0},
            "ignition": {"rc": [list(p) for p in ignition]},
            "fleet": {},
        },
        [{"name": "A", "row": base[0], "col": base[1], "drones": drones}],
    )


def write_scenario(folder, values, bases, name: str = "s.toml"):
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    p.write_text(toml_text(values, bases, "a values test"))
    return p


def burned_mask(frames: np.ndarray) -> np.ndarray:
    last = frames[-1]
    return (last == BURNING) | (last == BURNED) | (last == QUENCHED)


# -- a values file counts as burn cost --------------------------------------------------------------
@pytest.mark.parametrize(
    "draw",
    [pytest.param(0, id="integers-0-5"), pytest.param(1, id="fractions"), pytest.param(2, id="zeros-and-hundreds")],
)
def test_value_lost_is_the_sum_of_the_burned_cells_values(draw, tmp_path):
    rng = np.random.default_rng(draw)
    v = [
        rng.integers(0, 6, (N, N)).astype(float),
        rng.uniform(0.0, 3.0, (N, N)),
        np.where(rng.random((N, N)) < 0.3, 100.0, 0.0),
    ][draw]
    (tmp_path / "v.asc").write_text(asc_text(v))
    p = write_scenario(tmp_path, *scenario_values("v.asc"))
    ep = run_episode(str(p), "greedy", 1)
    s = ep.summary
    burned = burned_mask(ep.frames)
    assert burned.sum() == s["burned_cells"] > 0
    assert s["value_lost"] == pytest.approx(float(v[burned].sum()), rel=1e-12)
    assert s["burn_cost"] == pytest.approx(s["value_lost"], rel=1e-12)
    plain = run_episode(str(write_scenario(tmp_path, *scenario_values(), name="plain.toml")), "greedy", 1).summary
    assert plain["value_lost"] == plain["burn_cost"] == plain["burned_cells"]


def test_summary_csv_and_report_carry_value_lost(tmp_path, capsys):
    v = np.ones((N, N))
    v[4:9, 15:20] = 40.0
    (tmp_path / "v.asc").write_text(asc_text(v))
    p = write_scenario(tmp_path, *scenario_values("v.asc"))
    out = tmp_path / "run"
    assert main(["run", "--scenario", str(p), "--planner", "greedy", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["value_lost"] == pytest.approx(s["burn_cost"]) and s["valued_cells"] == 25
    page = (out / "report.html").read_text()
    assert 'data-key="value_lost"' in page and "black outlines mark the cells worth more" in page
    assert "25 cells" in page
    # the run's scenario.toml names the grid in full: it reruns from any folder with the same values
    again = load_scenario(out / "scenario.toml")
    assert np.array_equal(build_world(again).landscape.value, v.reshape(-1))
    bench = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--scenarios",
                str(p),
                "--planners",
                "greedy",
                "--seeds",
                "1",
                "--workers",
                "1",
                "--out",
                str(bench),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((bench / "episodes.csv").open()))
    assert float(rows[0]["value_lost"]) == pytest.approx(float(rows[0]["burn_cost"]))
    assert float(rows[0]["value_lost"]) == pytest.approx(s["value_lost"])
    assert "burn cost (value lost)" in (bench / "table1.md").read_text()
    capsys.readouterr()


def test_the_map_outlines_the_valued_cells(tmp_path):
    from pyroswarm.report.episode import VALUED, episode_frames

    v = np.ones((N, N))
    v[4:9, 15:20] = 40.0
    (tmp_path / "v.asc").write_text(asc_text(v))
    valued = run_episode(str(write_scenario(tmp_path, *scenario_values("v.asc", horizon=1))), "none", 0)
    plain = run_episode(str(write_scenario(tmp_path, *scenario_values(horizon=1), name="p.toml")), "none", 0)
    black = [(episode_frames(ep)[0] == VALUED).all(axis=2).sum() for ep in (valued, plain)]
    assert black[0] > black[1] + 4 * 5 * 2  # at least a pixel a side of each outlined cell, over the text


def test_relative_values_path_is_the_scenario_folders(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    v = np.full((N, N), 2.0)
    folder.mkdir()
    (folder / "v.asc").write_text(asc_text(v))
    (tmp_path / "v.asc").write_text(asc_text(np.full((N, N), 7.0)))  # the working folder's is not read
    p = write_scenario(folder, *scenario_values("v.asc"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(tmp_path)
    assert build_world(load_scenario("scenarios/s.toml")).landscape.value.max() == 2.0
    monkeypatch.chdir(elsewhere)
    scn = load_scenario(p)
    assert np.array_equal(build_world(scn).landscape.value, v.reshape(-1))
    assert str((folder / "v.asc").resolve()) in scenario_toml(scn)


def _nonfuel_cell(tmp_path) -> tuple[int, int]:
    scn = load_scenario(write_scenario(tmp_path, *scenario_values(nonfuel=0.2), name="nf.toml"))
    k = int(np.flatnonzero(~build_world(scn).landscape.burnable)[0])
    return divmod(k, N)


def test_nodata_on_a_nonfuel_cell_is_worth_zero(tmp_path):
    r, c = _nonfuel_cell(tmp_path)
    v = np.full((N, N), 3.0)
    v[r, c] = -9999.0
    (tmp_path / "v.asc").write_text(asc_text(v))
    value = build_world(load_scenario(write_scenario(tmp_path, *scenario_values("v.asc", nonfuel=0.2)))).landscape.value
    assert value[r * N + c] == 0.0 and (np.delete(value, r * N + c) == 3.0).all()


def test_a_geotiff_values_grid_reads_as_its_ascii_twin(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from affine import Affine

    v = np.arange(N * N, dtype=np.float64).reshape(N, N) % 7
    with rasterio.open(
        tmp_path / "v.tif",
        "w",
        driver="GTiff",
        height=N,
        width=N,
        count=1,
        dtype="float64",
        transform=Affine(100.0, 0.0, 0.0, 0.0, -100.0, N * 100.0),
    ) as dst:
        dst.write(v, 1)
    (tmp_path / "v.asc").write_text(asc_text(v))
    got = [
        build_world(
            load_scenario(write_scenario(tmp_path, *scenario_values(f"v.{ext}"), name=f"{ext}.toml"))
        ).landscape.value
        for ext in ("tif", "asc")
    ]
    assert np.array_equal(got[0], got[1]) and np.array_equal(got[0], v.reshape(-1))


def _grid(v):
    return lambda path, tmp: path.write_text(asc_text(v))


def _bad_nodata(path, tmp):
    v = np.ones((N, N))
    v[3, 4] = -9999.0  # a C-2 cell: every cell of the nonfuel_fraction 0 landscape has fuel
    path.write_text(asc_text(v))


def _fifo(path, tmp):
    os.mkfifo(path)


def _with(v, r, c, x):
    v = v.copy()
    v[r, c] = x
    return v


ONES = np.ones((N, N))
BAD_VALUES = [
    # (id, values key, how the file is made, fragment of the message)
    ("wrong-shape", "v.asc", _grid(np.ones((N, N - 1))), f"values grid is {N}x{N - 1} (rows x cols), expected {N}x{N}"),
    ("negative", "v.asc", _grid(_with(ONES, 2, 5, -1.0)), "got -1 at row 2, col 5"),
    ("past-max", "v.asc", _grid(_with(ONES, 7, 1, 1e6)), "values must be numbers in [0, 1000]"),
    ("nan", "v.asc", lambda p, t: p.write_text(asc_text(ONES).replace("1.0", "nan", 1)), "finite"),
    ("inf", "v.asc", lambda p, t: p.write_text(asc_text(ONES).replace("1.0", "inf", 1)), "finite"),
    ("nodata-on-fuel", "v.asc", _bad_nodata, "NODATA at row 3, col 4, a cell with fuel"),
    ("not-a-grid", "v.asc", lambda p, t: p.write_text("hello\n"), "header lacks"),
    ("binary", "v.asc", lambda p, t: p.write_bytes(b"\xff\xfe\x00garbage"), "not a UTF-8 text file"),
    ("fifo", "v.asc", _fifo, "named pipe (FIFO)"),
    ("folder", "v.asc", lambda p, t: p.mkdir(), "found a folder"),
    ("missing", "v.asc", lambda p, t: None, "cannot read an ESRI ASCII grid"),
    ("suffix", "v.csv", lambda p, t: p.write_text(asc_text(ONES)), "expected an ESRI ASCII grid (.asc) or a GeoTIFF"),
    ("tif-garbage", "v.tif", lambda p, t: p.write_bytes(b"II*\x00" + bytes(range(256)) * 4), "cannot read GeoTIFF"),
]


@pytest.mark.parametrize(("key", "make", "fragment"), [pytest.param(*e[1:], id=e[0]) for e in BAD_VALUES])
def test_bad_values_files_are_one_line_errors(key, make, fragment, tmp_path, capsys):
    if key.endswith(".tif"):
        pytest.importorskip("rasterio")
    grid = tmp_path / key
    make(grid, tmp_path)
    p = write_scenario(tmp_path, *scenario_values(key))
    out = tmp_path / "out"
    code = main(["run", "--scenario", str(p), "--planner", "greedy", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f"{p}: landscape.values: {grid}" in err and fragment in err, err
    assert not out.exists()


# -- communities ------------------------------------------------------------------------------------
def _valued_world(tmp_path, **kw):
    values, bases = scenario_values(**kw)
    return build_world(load_scenario(write_scenario(tmp_path, values, bases, name="c.toml")))


def _clusters(mask: np.ndarray) -> list[list[tuple[int, int]]]:
    """8-connected components of a boolean grid."""
    seen = np.zeros_like(mask)
    out = []
    for r, c in zip(*np.nonzero(mask), strict=True):
        if seen[r, c]:
            continue
        stack, comp = [(r, c)], []
        seen[r, c] = True
        while stack:
            a, b = stack.pop()
            comp.append((a, b))
            for da in (-1, 0, 1):
                for db in (-1, 0, 1):
                    x, y = a + da, b + db
                    if 0 <= x < mask.shape[0] and 0 <= y < mask.shape[1] and mask[x, y] and not seen[x, y]:
                        seen[x, y] = True
                        stack.append((x, y))
        out.append(comp)
    return out


def _four_connected(cells: list[tuple[int, int]]) -> bool:
    todo, seen = [cells[0]], {cells[0]}
    cs = set(cells)
    while todo:
        r, c = todo.pop()
        for x in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if x in cs and x not in seen:
                seen.add(x)
                todo.append(x)
    return len(seen) == len(cells)


@pytest.mark.parametrize(
    ("seed", "count", "cells", "value", "nonfuel"),
    [
        pytest.param(0, 1, 9, 50.0, 0.0, id="one-of-9"),
        pytest.param(3, 3, 9, 50.0, 0.1, id="three-of-9-patchy"),
        pytest.param(7, 4, 5, 12.5, 0.15, id="four-of-5"),
        pytest.param(11, 2, 25, 1000.0, 0.0, id="two-of-25-at-the-cap"),
    ],
)
def test_communities_are_placed_as_asked(seed, count, cells, value, nonfuel, tmp_path):
    kw = dict(seed=seed, communities=count, community_cells=cells, community_value=value, nonfuel=nonfuel)
    world = _valued_world(tmp_path, **kw)
    v = world.landscape.value.reshape(N, N)
    valued = v != 1.0
    assert valued.sum() == count * cells and (v[valued] == value).all()
    assert world.landscape.burnable.reshape(N, N)[valued].all()
    comps = _clusters(valued)
    assert len(comps) == count and all(len(c) == cells for c in comps)
    for comp in comps:
        assert _four_connected(comp)
        rc = np.array(comp, dtype=float)
        if nonfuel == 0:  # on open ground a cluster is a disc: no cell far past the radius of its area
            assert np.hypot(*(rc - rc.mean(axis=0)).T).max() <= math.sqrt(cells / math.pi) + 1.5
    for r0, c0 in ((6, 8), (23, 8)):
        rr, cc = np.nonzero(valued)
        assert np.hypot(rr - r0, cc - c0).min() >= COMMUNITY_MIN_DISTANCE
    again = _valued_world(tmp_path, **kw).landscape.value
    other = _valued_world(tmp_path, **{**kw, "seed": seed + 1}).landscape.value
    assert np.array_equal(again, world.landscape.value) and not np.array_equal(other, world.landscape.value)


def test_communities_go_on_top_of_a_values_file(tmp_path):
    (tmp_path / "v.asc").write_text(asc_text(np.full((N, N), 3.0)))
    v = _valued_world(tmp_path, values="v.asc", communities=2, seed=5).landscape.value
    assert (v == 50.0).sum() == 18 and (v == 3.0).sum() == N * N - 18


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        pytest.param(
            dict(communities=40, community_cells=50),
            "landscape.communities: no room for 40 clusters of 50",
            id="no-room",
        ),
        pytest.param(
            dict(communities=1, community_cells=N * N),
            "landscape.communities: no room for 1 clusters",
            id="bigger-than-the-map",
        ),
    ],
)
def test_communities_without_room_are_an_error(edit, fragment, tmp_path, capsys):
    p = write_scenario(tmp_path, *scenario_values(**edit))
    code = main(["run", "--scenario", str(p), "--planner", "greedy", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and f"{p}: {fragment}" in err, err
    assert not (tmp_path / "out").exists()


def test_communities_need_a_generated_landscape(tmp_path):
    values = load_scenario("forest20-a").values()
    bases = values["fleet"].pop("bases")
    values["landscape"] = {"instance": "Sub20x20", "communities": 2}
    with pytest.raises(InputError, match="landscape.communities applies to a generated landscape only"):
        load_scenario(write_scenario(tmp_path, values, bases))


# -- the planner sees values ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "valued_fire", [pytest.param("north", id="north-fire-threatens"), pytest.param("south", id="south-fire-threatens")]
)
def test_mip_ccro_fights_the_fire_that_threatens_value(valued_fire, tmp_path):
    """Two like fires, north (row 6) and south (row 23), wind from the west; one base east of both with
    too few drones for both. A cluster worth 100 a cell downwind of one fire draws the first slot's
    sorties to it, more than that fire gets without it."""
    from pyroswarm.mission.env import MissionEnv
    from pyroswarm.plan.planners import get_planner

    v = np.ones((N, N))
    rows = slice(4, 9) if valued_fire == "north" else slice(21, 26)
    v[rows, 15:20] = 100.0
    (tmp_path / "v.asc").write_text(asc_text(v))
    split = {}
    for name, key in (("valued", "v.asc"), ("plain", None)):
        env = MissionEnv(load_scenario(write_scenario(tmp_path, *scenario_values(key, horizon=6), name=f"{name}.toml")))
        obs, _ = env.reset(seed=0)
        inst = obs.instance
        res = get_planner("mip-ccro")(inst, time_limit=30, seed=0)
        north = sum(int(inst.cells[s.cell]) // N < N // 2 for s in res.sorties)
        split[name] = {"north": north, "south": len(res.sorties) - north}
    other = "south" if valued_fire == "north" else "north"
    assert split["valued"][valued_fire] > split["valued"][other]
    assert split["valued"][valued_fire] > split["plain"][valued_fire]


# -- the values suite -------------------------------------------------------------------------------
def test_values_suite_draws_only_valued_scenarios(tmp_path):
    from pyroswarm.mission.suite import draw_scenario, draw_suite, parse_suite, write_suite

    assert parse_suite("values:3:2", kinds=True) == (3, 2, "values")
    assert parse_suite("random:4", kinds=True) == (4, 0, "random") and parse_suite("values:5") == (5, 0)
    for bad in ("values:0", "values", "value:3", "values:3:x"):
        with pytest.raises(InputError, match="--suite"):
            parse_suite(bad)
    three = draw_suite(3, 6, "values")
    assert [s.toml for s in three[:2]] == [s.toml for s in draw_suite(2, 6, "values")]
    assert draw_scenario(6, 1, "values").toml == three[1].toml != draw_scenario(6, 1).toml
    for p in write_suite(3, 6, tmp_path / "suite", kind="values"):
        scn = load_scenario(p)
        lv = scn.landscape
        assert lv.generator and 1 <= len(lv.community_rc) <= 4 and 4 <= lv.community_cells <= 16
        value = build_world(scn).landscape.value
        assert (value == lv.community_value).sum() == len(lv.community_rc) * lv.community_cells
        assert p.name.startswith("values6-")


def test_values_suite_communities_lie_in_the_fires_path(tmp_path):
    """Every community grows from a cell the unfought fire reaches within THREAT_REACH slots of
    detection, and the unfought fire burns value there (so every drawn community is at risk)."""
    from pyroswarm.mission.suite import THREAT_REACH, write_suite
    from pyroswarm.mission.world import ignite

    for p in write_suite(4, 11, tmp_path / "suite", kind="values"):
        world = build_world(load_scenario(p))
        state = ignite(world)
        before = state.ever_ignited()[0].copy()
        for _ in range(THREAT_REACH):
            world.sim.step(state)
        reached = state.ever_ignited()[0] & ~before
        for r, c in world.scenario.landscape.community_rc:
            assert reached[r, c], (p.name, r, c)
        lost = episode_value(world, reached)
        assert lost > reached.sum()  # the fire's path holds cells worth more than ordinary ones


def episode_value(world, mask) -> float:
    return float(world.landscape.value.reshape(mask.shape)[mask].sum())


def test_random_suite_values_a_share_of_its_generated_landscapes():
    from pyroswarm.mission.suite import VALUES_SHARE, draw_suite

    drawn = [s.toml for s in draw_suite(40, 12)]
    generated = [t for t in drawn if 'generator = "patchy"' in t]
    valued = [t for t in generated if "community_rc" in t]
    assert not any("community_rc" in t for t in drawn if "instance =" in t)
    assert 0 < len(valued) < len(generated)
    assert abs(len(valued) / len(generated) - VALUES_SHARE) < 0.3


def _rc_scenario(tmp_path, rc, **land):
    values, bases = scenario_values(community_rc=rc, community_cells=5, **land)
    return write_scenario(tmp_path, values, bases, "rc.toml")


def test_community_rc_grows_each_cluster_from_its_cell(tmp_path):
    p = _rc_scenario(tmp_path, [[2, 2], [15, 17]], community_value=30.0)
    world = build_world(load_scenario(p))
    value = world.landscape.value.reshape(world.landscape.rows, world.landscape.cols)
    assert value[2, 2] == 30.0 and value[15, 17] == 30.0
    assert (value == 30.0).sum() == 10
    near = np.zeros_like(value, dtype=bool)
    near[0:6, 0:6] = True
    assert (value[near] == 30.0).sum() == 5  # the first cluster is compact around its cell


@pytest.mark.parametrize(
    "rc, extra, fragment",
    [
        ([[2, 2]], {"communities": 2}, "landscape.communities (2) must be the number"),
        ([[2, 99]], {}, "landscape.community_rc [2, 99] is off the"),
        ([[2, 2], [2, 3]], {}, "landscape.community_rc [2, 3] is within"),
        ([[2, 2], [2, 2]], {}, "is given twice"),
        ([[2, -1]], {}, "count from 0"),
    ],
)
def test_bad_community_rc_is_a_one_line_error(rc, extra, fragment, tmp_path, capsys):
    p = _rc_scenario(tmp_path, rc, **extra)
    assert main(["run", "--scenario", str(p), "--planner", "none", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and "rc.toml" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "o").exists()


def test_bench_takes_a_values_suite(tmp_path, capsys):
    out = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--suite",
                "values:1:4",
                "--planners",
                "none",
                "--seeds",
                "1",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(rows) == 1 and float(rows[0]["value_lost"]) > float(rows[0]["burned_cells"]) - 1e-9
    assert [p.name for p in (out / "suite").glob("*.toml")] == ["values4-000.toml"]
    assert "--suite values:1:4" in (out / "table1.md").read_text()
    capsys.readouterr()


@pytest.mark.parametrize("where", ["the-file", "its-folder"])
def test_out_may_not_be_or_hold_the_values_file(where, tmp_path, capsys):
    from pyroswarm.cli import main

    data = tmp_path / "data"
    data.mkdir()
    (data / "v.asc").write_text(asc_text(np.full((N, N), 3.0)))
    p = write_scenario(tmp_path / "scen", *scenario_values(str(data / "v.asc")))
    out = data / "v.asc" if where == "the-file" else data
    before = (data / "v.asc").read_bytes()
    assert main(["run", "--scenario", str(p), "--planner", "greedy", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    want = "exists and is not a folder" if where == "the-file" else "an input of this command"
    assert len(err) == 1 and want in err[0], err
    assert (data / "v.asc").read_bytes() == before and sorted(x.name for x in data.iterdir()) == ["v.asc"]
