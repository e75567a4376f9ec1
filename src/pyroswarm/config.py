"""Scenario files (TOML): the keys of docs/scenarios.md, validated with errors that name the key.

Units are in the key names. Every unknown key is an error with a "did you mean" when one is close.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from pyroswarm.errors import InputError

# section -> key -> (type, default); a default of ... means required
SCHEMA: dict[str, dict[str, tuple[type | tuple, Any]]] = {
    "": {"name": (str, "scenario"), "seed": (int, 0), "slot_minutes": ((int, float), 60.0),
         "horizon_slots": (int, 12), "detection_delay_minutes": ((int, float), 120.0)},
    "landscape": {"instance": (str, None), "generator": (str, None), "rows": (int, 40), "cols": (int, 40),
                  "cell_size_m": ((int, float), 100.0), "fuel_types": (list, ["C-2", "C-3", "O-1a"]),
                  "nonfuel_fraction": ((int, float), 0.1), "relief_m": ((int, float), 0.0),
                  "seed": (int, 0)},
    "weather": {"file": (str, None), "ws_kmh": ((int, float), None), "wd_deg": ((int, float), None),
                "ffmc": ((int, float), 90.0), "bui": ((int, float), 60.0)},
    "ignition": {"cells": (list, None), "rc": (list, None)},
    "fleet": {"speed_m_per_min": ((int, float), 900.0), "battery_range_m": ((int, float), 30000.0),
              "battery_swap_below": ((int, float), 0.2), "bases": (list, ...)},
    "drops": {"intensity_kw_per_m_per_drop": ((int, float), 4000.0)},
    "delivery": {"mean_minutes": ((int, float), 3.0), "cv": ((int, float), 0.4),
                 "correlation_length_m": ((int, float), 300.0)},
    "objective": {"burn": ((int, float), 1.0), "base": ((int, float), 2.0), "move": ((int, float), 0.0005),
                  "lookahead": (str, "mission"), "future_slots": (int, 0), "future_samples": (int, 4)},
    "safety": {"safe_distance_m": ((int, float), 300.0), "risk": ((int, float), 0.05)},
    "spread": {"ros_cv": ((int, float), 0.0)},
}
# objective.lookahead: "mission" weighs the burn a plan leaves until the horizon (the default);
# "slot" is the paper's one-slot objective C_t+1
LOOKAHEADS = ("mission", "slot")
BASE_KEYS = {"name": str, "row": int, "col": int, "drones": int}


@dataclass(frozen=True)
class Base:
    name: str
    row: int
    col: int
    drones: int


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: `values[section][key]` for every key of SCHEMA, plus the bases."""

    path: str
    values: dict[str, dict[str, Any]]
    bases: tuple[Base, ...] = field(default=())

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.values[section]


def with_lookahead(scn: Scenario, lookahead: str | None) -> Scenario:
    """The scenario with objective.lookahead replaced (None: as it is)."""
    if lookahead is None:
        return scn
    if lookahead not in LOOKAHEADS:
        raise InputError(f"--lookahead: expected one of {', '.join(LOOKAHEADS)}, got {lookahead!r}")
    values = {k: dict(v) for k, v in scn.values.items()}
    values["objective"]["lookahead"] = lookahead
    return Scenario(scn.path, values, scn.bases)


def _did_you_mean(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _check_type(where: str, value: Any, kind) -> Any:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if isinstance(value, bool) and bool not in kinds:
        raise InputError(f"{where}: expected {' or '.join(k.__name__ for k in kinds)}, got {value!r}")
    if not isinstance(value, kinds):
        raise InputError(f"{where}: expected {' or '.join(k.__name__ for k in kinds)}, got "
                         f"{type(value).__name__} {value!r}")
    return float(value) if float in kinds and not isinstance(value, bool) else value


def bundled_scenarios() -> dict[str, Path]:
    root = Path(str(resources.files("pyroswarm") / "scenarios"))
    return {p.stem: p for p in sorted(root.glob("*.toml"))} if root.is_dir() else {}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file, or a bundled scenario by name."""
    text = str(name_or_path)
    path = Path(text)
    if not path.exists():
        bundled = bundled_scenarios()
        if text not in bundled:
            raise InputError(f"scenario {text!r}: no such file and no bundled scenario of that name"
                             f"{_did_you_mean(text, bundled)}")
        path = bundled[text]
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        from pyroswarm.fire.io import not_text

        raise not_text(path, exc) from None
    values: dict[str, dict[str, Any]] = {}
    for section, keys in SCHEMA.items():
        src = raw if section == "" else raw.get(section, {})
        if section and not isinstance(src, dict):
            raise InputError(f"{path}: [{section}] must be a table")
        out = {}
        for key, (kind, default) in keys.items():
            where = f"{path}: {section + '.' if section else ''}{key}"
            if key in src:
                out[key] = _check_type(where, src[key], kind)
            elif default is ...:
                raise InputError(f"{where}: required key is missing")
            else:
                out[key] = default
        allowed = set(keys) | (set(SCHEMA) - {""} if section == "" else set())
        for key in src:
            if key not in allowed:
                raise InputError(f"{path}: unknown key {(section + '.') if section else ''}{key}"
                                 f"{_did_you_mean(key, allowed)}")
        values[section] = out
    bases = []
    for k, b in enumerate(values["fleet"]["bases"]):
        where = f"{path}: fleet.bases[{k}]"
        if not isinstance(b, dict):
            raise InputError(f"{where}: expected a table with name, row, col, drones")
        for key in b:
            if key not in BASE_KEYS:
                raise InputError(f"{where}: unknown key {key}{_did_you_mean(key, BASE_KEYS)}")
        for key, kind in BASE_KEYS.items():
            if key not in b:
                raise InputError(f"{where}.{key}: required key is missing")
            _check_type(f"{where}.{key}", b[key], kind)
        if b["drones"] < 0:
            raise InputError(f"{where}.drones: must be >= 0, got {b['drones']}")
        bases.append(Base(b["name"], b["row"], b["col"], b["drones"]))
    if not bases:
        raise InputError(f"{path}: fleet.bases: expected at least one base")
    _check_values(path, values)
    return Scenario(str(path), values, tuple(bases))


def _check_values(path: Path, v: dict[str, dict[str, Any]]) -> None:
    def positive(section, key):
        if not v[section][key] > 0:
            raise InputError(f"{path}: {section + '.' if section else ''}{key} must be positive, got {v[section][key]}")

    for section, key in (("", "slot_minutes"), ("", "horizon_slots"), ("fleet", "speed_m_per_min"),
                         ("fleet", "battery_range_m"), ("drops", "intensity_kw_per_m_per_drop"),
                         ("delivery", "mean_minutes"), ("delivery", "correlation_length_m")):
        positive(section, key)
    if v[""]["detection_delay_minutes"] < 0:
        raise InputError(f"{path}: detection_delay_minutes must be >= 0, got {v['']['detection_delay_minutes']}")
    if v["spread"]["ros_cv"] < 0:
        raise InputError(f"{path}: spread.ros_cv must be >= 0, got {v['spread']['ros_cv']}")
    if not 0 < v["safety"]["risk"] < 1:
        raise InputError(f"{path}: safety.risk must be in (0, 1), got {v['safety']['risk']}")
    if not 0 <= v["fleet"]["battery_swap_below"] < 1:
        raise InputError(f"{path}: fleet.battery_swap_below must be in [0, 1), got {v['fleet']['battery_swap_below']}")
    o = v["objective"]
    if o["lookahead"] not in LOOKAHEADS:
        raise InputError(f"{path}: objective.lookahead: expected one of {', '.join(map(repr, LOOKAHEADS))}, got "
                         f"{o['lookahead']!r}")
    if o["future_slots"] < 0:
        raise InputError(f"{path}: objective.future_slots must be >= 0 (0: horizon_slots - 1), got {o['future_slots']}")
    if o["future_samples"] < 1:
        raise InputError(f"{path}: objective.future_samples must be >= 1, got {o['future_samples']}")
    for key in ("burn", "base", "move"):
        if o[key] < 0:
            raise InputError(f"{path}: objective.{key} must be >= 0, got {o[key]}")
    lsc = v["landscape"]
    if (lsc["instance"] is None) == (lsc["generator"] is None):
        raise InputError(f"{path}: landscape: give exactly one of instance or generator")
    if lsc["generator"] is not None and lsc["generator"] != "patchy":
        raise InputError(f"{path}: landscape.generator: expected 'patchy', got {lsc['generator']!r}")
    w = v["weather"]
    if w["file"] is None and (w["ws_kmh"] is None or w["wd_deg"] is None):
        raise InputError(f"{path}: weather: give file, or ws_kmh and wd_deg for constant weather")
    ig = v["ignition"]
    if (ig["cells"] is None) == (ig["rc"] is None):
        raise InputError(f"{path}: ignition: give exactly one of cells or rc")


def _toml_value(v, digits: int | None = None) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, digits) for x in v) + "]"
    if isinstance(v, float):
        return repr(v if digits is None else round(v, digits))
    return str(v)


def toml_text(values: dict[str, dict[str, Any]], bases: list[dict], comment: str, digits: int | None = None) -> str:
    """A scenario file: `values[section][key]` (None values left out: they are the unset defaults)
    and the bases as [[fleet.bases]] tables. Floats are written in full (repr), so a file written
    and read back gives the same values, or rounded to `digits` places."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f"{k} = {_toml_value(v, digits)}" for k, v in values[""].items() if v is not None]
    for section, keys in values.items():
        if section == "":
            continue
        lines += ["", f"[{section}]"] + [f"{k} = {_toml_value(v, digits)}" for k, v in keys.items()
                                          if v is not None and k != "bases"]
        if section == "fleet":
            for b in bases:
                lines += ["[[fleet.bases]]"] + [f"{k} = {_toml_value(v, digits)}" for k, v in b.items()]
    return "\n".join(lines) + "\n"


def scenario_toml(scn: Scenario, comment: str = "") -> str:
    """The resolved scenario as a file that loads back to the same values: every key, defaults
    included; a landscape folder given by path is written as an absolute path (a bundled instance
    keeps its name), so the file works from any folder."""
    values = {sec: dict(keys) for sec, keys in scn.values.items()}
    inst = values["landscape"].get("instance")
    if inst is not None and Path(inst).exists():
        values["landscape"]["instance"] = str(Path(inst).resolve())
    bases = [{"name": b.name, "row": b.row, "col": b.col, "drones": b.drones} for b in scn.bases]
    where = Path(scn.path).name
    return toml_text(values, bases, comment or f"scenario {scn['']['name']} ({where}) as resolved, every default "
                                               f"written out")
