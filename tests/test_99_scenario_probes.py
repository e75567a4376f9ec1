"""The probe table of bad scenario files: every key of every section given values a careless or
hostile user might write (nan, inf, out of range, the wrong type, duplicates, keys that would be
ignored), each run through `pyroswarm run`. Each must end in exit 2 with one line on stderr that names
the file and the key, no traceback, and no output folder.

The table is built from the scenario model itself (`pyroswarm.config.SECTIONS`), so a key added to
the model is probed without editing this file."""

from __future__ import annotations

import math
from dataclasses import fields

import pytest

from pyroswarm.cli import main
from pyroswarm.config import SECTIONS, load_scenario, toml_text

NUMERIC = ("int", "float", "float?")


def base_values(generated: bool = False) -> tuple[dict, list[dict]]:
    """forest20-a as {section: {key: value}} (constant weather), or with a generated landscape."""
    values = load_scenario("forest20-a").values()
    bases = values["fleet"].pop("bases")
    if generated:
        values["landscape"] = {
            "generator": "patchy",
            "rows": 20,
            "cols": 20,
            "cell_size_m": 100.0,
            "fuel_types": ["C-2"],
            "nonfuel_fraction": 0.0,
            "relief_m": 0.0,
            "seed": 0,
        }
    else:
        values["landscape"] = {"instance": "Sub20x20"}
    return values, bases


def bad_numbers(meta: dict) -> list:
    kind, lo, hi = meta["kind"], meta["lo"], meta["hi"]
    out: list = [math.nan, math.inf, -math.inf, "ten", True, [1]]
    if lo is not None:
        out.append(lo - 1 if kind == "int" else lo - 0.5)
        if meta["open_lo"]:
            out.append(0 if kind == "int" else 0.0)
        out.append(hi * 2 + 1 if kind == "int" else hi * 2.0 + 1.0)
        if meta["open_hi"]:
            out.append(hi)
    if kind == "int":
        out.append(1.5)
    return out


def numeric_probes():
    for section, cls in SECTIONS.items():
        for f in fields(cls):
            if f.metadata["kind"] not in NUMERIC:
                continue
            key = f"{section}.{f.name}" if section else f.name
            for v in bad_numbers(f.metadata):
                yield pytest.param(section, f.name, v, key, id=f"{key}={v!r}")


EDITS = [
    # (id, edit of (values, bases), fragment the message must hold); generated=True edits a generated landscape
    ("name-number", lambda v, b: v[""].update(name=5), "name: expected a string"),
    ("name-empty", lambda v, b: v[""].update(name=""), "name: expected letters"),
    ("name-escape", lambda v, b: v[""].update(name="../../escape"), "name: expected letters"),
    ("name-slash", lambda v, b: v[""].update(name="a/b"), "name: expected letters"),
    ("name-hidden", lambda v, b: v[""].update(name=".hidden"), "name: expected letters"),
    ("instance-number", lambda v, b: v["landscape"].update(instance=5), "landscape.instance: expected a string"),
    ("instance-missing", lambda v, b: v["landscape"].update(instance="NoSuchForest"), "NoSuchForest"),
    (
        "instance-empty",
        lambda v, b: v["landscape"].update(instance=""),  # "" would name the working folder
        "landscape.instance: expected a non-empty string, got ''",
    ),
    (
        "instance-and-generator",
        lambda v, b: v["landscape"].update(generator="patchy"),
        "landscape: give exactly one of instance or generator",
    ),
    ("no-landscape", lambda v, b: v.update(landscape={}), "landscape: give exactly one of instance or generator"),
    ("instance-with-rows", lambda v, b: v["landscape"].update(rows=30), "landscape.rows applies to a generated"),
    (
        "instance-with-fuels",
        lambda v, b: v["landscape"].update(fuel_types=["C-2"]),
        "landscape.fuel_types applies to a generated",
    ),
    ("lookahead-unknown", lambda v, b: v["objective"].update(lookahead="day"), "objective.lookahead: expected one of"),
    ("lookahead-number", lambda v, b: v["objective"].update(lookahead=3), "objective.lookahead: expected a string"),
    (
        "weather-file-and-wind",
        lambda v, b: v["weather"].update(file="Weathers/Weather1.csv"),
        "weather: give file, or ws_kmh and wd_deg for constant weather, not both",
    ),
    ("weather-no-direction", lambda v, b: v["weather"].pop("wd_deg"), "weather: give file, or ws_kmh and wd_deg"),
    ("weather-nothing", lambda v, b: v.update(weather={}), "weather: give file, or ws_kmh and wd_deg"),
    ("weather-file-number", lambda v, b: v.update(weather={"file": 5}), "weather.file: expected a string"),
    ("weather-file-empty", lambda v, b: v.update(weather={"file": " "}), "weather.file: expected a non-empty string"),
    (
        "weather-file-missing",
        lambda v, b: v.update(weather={"file": "Weathers/none.csv"}),
        "weather.file 'Weathers/none.csv' not found",
    ),
    (
        "weather-file-and-ffmc",
        lambda v, b: v.update(weather={"file": "Weathers/Weather1.csv", "ffmc": 80.0}),
        "weather.ffmc applies to constant weather only",
    ),
    ("ignition-both", lambda v, b: v["ignition"].update(rc=[[4, 14]]), "ignition: give exactly one of cells or rc"),
    ("ignition-none", lambda v, b: v.update(ignition={}), "ignition: give exactly one of cells or rc"),
    ("cells-empty", lambda v, b: v["ignition"].update(cells=[]), "ignition.cells: expected a non-empty list"),
    ("cells-zero", lambda v, b: v["ignition"].update(cells=[0]), "ignition.cells: cell ids are 1-based"),
    ("cells-twice", lambda v, b: v["ignition"].update(cells=[95, 95]), "ignition.cells: cell 95 is given twice"),
    ("cells-text", lambda v, b: v["ignition"].update(cells=["a"]), "ignition.cells: expected integer cell ids"),
    ("cells-float", lambda v, b: v["ignition"].update(cells=[9.5]), "ignition.cells: expected integer cell ids"),
    ("cells-bool", lambda v, b: v["ignition"].update(cells=[True]), "ignition.cells: expected integer cell ids"),
    ("cells-scalar", lambda v, b: v["ignition"].update(cells=95), "ignition.cells: expected a non-empty list"),
    ("cells-off-grid", lambda v, b: v["ignition"].update(cells=[99999]), "cell 99999 is out of range"),
    ("cells-nonfuel", lambda v, b: v["ignition"].update(cells=[1]), "ignition"),
    ("rc-short", lambda v, b: v.update(ignition={"rc": [[1]]}), "ignition.rc: expected [[row, col], ...]"),
    ("rc-negative", lambda v, b: v.update(ignition={"rc": [[-1, 2]]}), "ignition.rc: rows and columns count from 0"),
    (
        "rc-twice",
        lambda v, b: v.update(ignition={"rc": [[4, 14], [4, 14]]}),
        "ignition.rc: cell [4, 14] is given twice",
    ),
    ("rc-text", lambda v, b: v.update(ignition={"rc": "x"}), "ignition.rc: expected a non-empty list"),
    ("rc-off-grid", lambda v, b: v.update(ignition={"rc": [[40, 2]]}), "ignition.rc [40, 2] is off the 20x20 grid"),
    ("fuel-unknown", lambda v, b: v["landscape"].update(fuel_types=["Z-9"]), "unknown FBP fuel type 'Z-9'", True),
    (
        "fuel-empty",
        lambda v, b: v["landscape"].update(fuel_types=[]),
        "landscape.fuel_types: expected a non-empty",
        True,
    ),
    (
        "fuel-number",
        lambda v, b: v["landscape"].update(fuel_types=[2]),
        "landscape.fuel_types: expected a non-empty",
        True,
    ),
    (
        "generator-unknown",
        lambda v, b: v["landscape"].update(generator="hex"),
        "landscape.generator: expected 'patchy'",
        True,
    ),
    ("bases-none", lambda v, b: b.clear(), "fleet.bases: expected at least one"),
    ("base-name-twice", lambda v, b: b[1].update(name=b[0]["name"]), "fleet.bases[1].name: base 'NW' is named twice"),
    ("base-same-cell", lambda v, b: b[1].update(row=b[0]["row"], col=b[0]["col"]), "are both at row 0, col 0"),
    ("base-drones-negative", lambda v, b: b[0].update(drones=-1), "fleet.bases[0].drones: expected an integer in"),
    ("base-drones-huge", lambda v, b: b[0].update(drones=10**6), "fleet.bases[0].drones: expected an integer in"),
    ("base-row-negative", lambda v, b: b[0].update(row=-1), "fleet.bases[0]: rows and columns count from 0"),
    ("base-row-float", lambda v, b: b[0].update(row=1.5), "fleet.bases[0].row: expected an integer"),
    ("base-name-empty", lambda v, b: b[0].update(name=" "), "fleet.bases[0].name: expected a non-empty string"),
    ("base-name-number", lambda v, b: b[0].update(name=3), "fleet.bases[0].name: expected a non-empty string"),
    ("base-missing-key", lambda v, b: b[0].pop("drones"), "fleet.bases[0].drones: required key is missing"),
    ("base-unknown-key", lambda v, b: b[0].update(drone=1), "fleet.bases[0]: unknown key drone (did you mean"),
    ("base-off-grid", lambda v, b: b[1].update(row=45), "fleet.bases[1] (SE) at row 45, col 19 is off the 20x20"),
    ("base-on-ignition", lambda v, b: b[1].update(row=4, col=14), "is on an ignition cell"),
    (
        "delay-not-multiple",
        lambda v, b: v[""].update(detection_delay_minutes=90.0),
        "detection_delay_minutes (90) must be a multiple of slot_minutes (60)",
    ),
    (
        "delivery-longer-than-slot",
        lambda v, b: v["delivery"].update(mean_minutes=60.0),
        "delivery.mean_minutes (60) must be below slot_minutes (60)",
    ),
    ("unknown-top-key", lambda v, b: v[""].update(horizon_slot=3), "unknown key horizon_slot (did you mean"),
]
for _section in SECTIONS:
    if _section:
        EDITS.append(
            (
                f"unknown-key-{_section}",
                lambda v, b, s=_section: v[s].update(colour=1),
                f"unknown key {_section}.colour",
            )
        )


def write(tmp_path, values, bases) -> str:
    p = tmp_path / "probe.toml"
    p.write_text(toml_text(values, bases, "a probe"))
    return str(p)


def run_probe(path: str, tmp_path, capsys) -> tuple[int, str, object]:
    out = tmp_path / "out"
    code = main(["run", "--scenario", path, "--planner", "greedy", "--out", str(out)])
    return code, capsys.readouterr().err, out


@pytest.mark.parametrize(("section", "key", "value", "named"), list(numeric_probes()))
def test_bad_numbers_in_every_key(section, key, value, named, tmp_path, capsys):
    values, bases = base_values(generated=section == "landscape")
    values[section][key] = value
    path = write(tmp_path, values, bases)
    code, err, out = run_probe(path, tmp_path, capsys)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f"{path}: {named}" in err, err
    assert not out.exists()


@pytest.mark.parametrize("edit", EDITS, ids=[e[0] for e in EDITS])
def test_bad_keys_and_rules(edit, tmp_path, capsys):
    _, change, fragment, *generated = edit
    values, bases = base_values(generated=bool(generated))
    change(values, bases)
    path = write(tmp_path, values, bases)
    code, err, out = run_probe(path, tmp_path, capsys)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert fragment in err and path in err, err
    assert not out.exists()


def test_the_probe_scenarios_are_good_before_the_edit(tmp_path):
    """The probes' base files load and build: each error above comes from the edit alone."""
    from pyroswarm.mission.world import build_world

    for generated in (False, True):
        values, bases = base_values(generated)
        build_world(load_scenario(write(tmp_path, values, bases)))


def test_docs_give_every_range_the_model_checks():
    """docs/scenarios.md's table of ranges is the model's: a range changed in one place fails here."""
    from pathlib import Path

    from pyroswarm.config import _range_text

    doc = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text()
    for section, cls in SECTIONS.items():
        for f in fields(cls):
            m = f.metadata
            if m["kind"] in NUMERIC and m["lo"] is not None:
                r = _range_text(m, m["kind"] == "int").replace("an integer in ", "integer ").replace("a number in ", "")
                assert f"| `{section + '.' if section else ''}{f.name}` | {r} |" in doc, (section, f.name, r)
