"""Scenario files (TOML): one typed, validated model of the keys of docs/scenarios.md.

`load_scenario` reads a file once and returns a frozen `Scenario`: one dataclass per section, every
value checked (type, finite, range, uniqueness, consistency between sections) with an error that
names the file, the key, what was expected and what was found. Every later stage receives this
object and reads attributes (`scn.fleet.speed_m_per_min`), never strings. Checks that need the
landscape (a base off the grid, an ignition on non-fuel) are made when the world is built
(`pyroswarm.mission.world.build_world`).

Units are in the key names. Every unknown key is an error with a "did you mean" when one is close.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from pyroswarm.errors import InputError

SEED_MAX = 2**32 - 1
LOOKAHEADS = ("mission", "slot")  # "mission": the burn a plan leaves until the horizon; "slot": the paper's C_t+1
VALUE_MAX = 1000.0  # the most a cell may be worth, in units of an ordinary fuel cell (landscape.values)
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")  # a name is part of default output paths (runs/NAME-...)


def _key(
    default: Any,
    kind: str,
    lo: float | None = None,
    hi: float | None = None,
    *,
    open_lo: bool = False,
    open_hi: bool = False,
    hint: str = "",
    probability: bool = False,
) -> Any:
    """A key's field: its default, its kind and its range. Kinds: int, float (ints accepted), str,
    str? / float? (no default), strs (a list of strings), cells, rc, bases. With probability, a value
    outside (0, 1) is refused as no probability first, then the range applies."""
    return field(
        default=default,
        metadata={
            "kind": kind,
            "lo": lo,
            "hi": hi,
            "open_lo": open_lo,
            "open_hi": open_hi,
            "hint": hint,
            "probability": probability,
        },
    )


@dataclass(frozen=True)
class General:
    """The top level of the file."""

    name: str = _key("scenario", "str")
    seed: int = _key(0, "int", 0, SEED_MAX)
    slot_minutes: float = _key(60.0, "float", 1.0, 1440.0)
    horizon_slots: int = _key(12, "int", 1, 1000)
    detection_delay_minutes: float = _key(120.0, "float", 0.0, 7 * 1440.0)
    # the planner `pyroswarm run` flies when --planner is not given: a run folder's scenario.toml
    # records its run's, so that `run --scenario FOLDER/scenario.toml` flies the episode again
    planner: str | None = _key(None, "str?")


@dataclass(frozen=True)
class LandscapeSpec:
    instance: str | None = _key(None, "str?")
    generator: str | None = _key(None, "str?")
    rows: int = _key(40, "int", 1, 5000)
    cols: int = _key(40, "int", 1, 5000)
    cell_size_m: float = _key(100.0, "float", 1.0, 10000.0)
    fuel_types: tuple[str, ...] = _key(("C-2", "C-3", "O-1a"), "strs")
    nonfuel_fraction: float = _key(0.1, "float", 0.0, 1.0, open_hi=True)
    relief_m: float = _key(0.0, "float", 0.0, 9000.0)
    seed: int = _key(0, "int", 0, SEED_MAX)
    # values at risk: a grid of per-cell values (relative to the scenario file's folder), and clusters of
    # valued cells a generated landscape places by its seed (pyroswarm.fire.generate.place_communities)
    values: str | None = _key(None, "str?")
    communities: int = _key(0, "int", 0, 1000)
    community_cells: int = _key(9, "int", 1, 10000)
    # capped as the objective weights are, so that burn x value stays within what the solver computes with
    community_value: float = _key(50.0, "float", 0.0, VALUE_MAX)
    # where the clusters grow from, [[row, col], ...], one per community; unset: drawn by the seed
    community_rc: tuple[tuple[int, int], ...] | None = _key(None, "rc")
    # "fbp": Canadian FBP fuel codes; "sb40": LANDFIRE FBFM40 codes (Scott & Burgan 40, Anderson 13),
    # spread by Behave's Rothermel model (pyroswarm.fire.sb40)
    fuel_system: str = _key("fbp", "str")


@dataclass(frozen=True)
class WeatherSpec:
    file: str | None = _key(None, "str?")
    ws_kmh: float | None = _key(None, "float?", 0.0, 300.0)
    wd_deg: float | None = _key(None, "float?", 0.0, 360.0)
    ffmc: float = _key(90.0, "float", 0.0, 101.0)
    bui: float = _key(60.0, "float", 0.0, 1000.0)
    # sb40 only: a Scott & Burgan moisture scenario ("D1L1" .. "D4L4") or a table of the five
    # fractions (one_hour, ten_hour, hundred_hour, live_herbaceous, live_woody); unset: D2L2
    fuel_moisture: Any = _key(None, "moisture")


@dataclass(frozen=True)
class IgnitionSpec:
    cells: tuple[int, ...] | None = _key(None, "cells")
    rc: tuple[tuple[int, int], ...] | None = _key(None, "rc")


@dataclass(frozen=True)
class Base:
    name: str
    row: int
    col: int
    drones: int


@dataclass(frozen=True)
class FleetSpec:
    # a flight takes distance / speed minutes and a sortie's reach is battery_range_m: a speed or range
    # near zero makes coefficients (1e300) that the solver refuses as input data
    speed_m_per_min: float = _key(900.0, "float", 1.0, 20000.0)
    battery_range_m: float = _key(30000.0, "float", 1.0, 1e7)
    battery_swap_below: float = _key(0.2, "float", 0.0, 1.0, open_hi=True)
    bases: tuple[Base, ...] = _key((), "bases")


@dataclass(frozen=True)
class DropsSpec:
    # a cell needs ceil(HFI / this) drops: below 1 kW/m a drop does nothing a real one does, and the
    # count would pass any fleet (fire.engine.drops_needed caps it at MAX_DROPS)
    intensity_kw_per_m_per_drop: float = _key(4000.0, "float", 1.0, 1e6)


@dataclass(frozen=True)
class DeliverySpec:
    mean_minutes: float = _key(3.0, "float", 0.0, 1440.0, open_lo=True)
    cv: float = _key(0.4, "float", 0.0, 10.0)
    correlation_length_m: float = _key(300.0, "float", 0.0, 1e7, open_lo=True)


@dataclass(frozen=True)
class ObjectiveSpec:
    # weights matter only relative to each other; past 1000 (burn x holdover 1e8) SCIP's LPs of the
    # Benders relaxation lose their numerics ("error in LP solver")
    burn: float = _key(1.0, "float", 0.0, 1000.0)
    base: float = _key(2.0, "float", 0.0, 1000.0)
    move: float = _key(0.0005, "float", 0.0, 1000.0)
    lookahead: str = _key("mission", "str")
    future_slots: int = _key(0, "int", 0, 1000, hint="0: horizon_slots - 1")
    future_samples: int = _key(4, "int", 1, 1000)
    holdover: float = _key(1.0, "float", 0.0, 1000.0)
    # mip-ccro's plan checked against a few alternatives by engine runs of the rest of the mission
    # (pyroswarm.mission.rollout.check); 0: the plan as the model gives it
    check_samples: int = _key(2, "int", 0, 100)


@dataclass(frozen=True)
class SafetySpec:
    safe_distance_m: float = _key(300.0, "float", 0.0, 1e5)
    # the chance constraint scales a sortie's spread by sqrt((1 - risk) / risk): risk 5e-324 gives 1e161,
    # past what the solver takes; and more than an even chance of an overrun is no safety margin
    risk: float = _key(0.05, "float", 1e-6, 0.5, probability=True)


@dataclass(frozen=True)
class SpreadSpec:
    ros_cv: float = _key(0.0, "float", 0.0, 5.0)


SECTIONS: dict[str, type] = {
    "": General,
    "landscape": LandscapeSpec,
    "weather": WeatherSpec,
    "ignition": IgnitionSpec,
    "fleet": FleetSpec,
    "drops": DropsSpec,
    "delivery": DeliverySpec,
    "objective": ObjectiveSpec,
    "safety": SafetySpec,
    "spread": SpreadSpec,
}
ATTR = {"": "general"}  # the Scenario attribute of a section: its name, but "general" for the top level
BASE_KEYS = {"name": str, "row": int, "col": int, "drones": int}


@dataclass(frozen=True)
class Scenario:
    """A resolved, validated scenario: one frozen section each, every default filled in."""

    path: str = field(compare=False)
    general: General
    landscape: LandscapeSpec
    weather: WeatherSpec
    ignition: IgnitionSpec
    fleet: FleetSpec
    drops: DropsSpec
    delivery: DeliverySpec
    objective: ObjectiveSpec
    safety: SafetySpec
    spread: SpreadSpec

    @property
    def name(self) -> str:
        return self.general.name

    @property
    def bases(self) -> tuple[Base, ...]:
        return self.fleet.bases

    def section(self, section: str):
        return getattr(self, ATTR.get(section, section))

    def values(self) -> dict[str, dict[str, Any]]:
        """{section: {key: value}} for every key (the bases as tables), as a TOML file writes them."""
        out: dict[str, dict[str, Any]] = {}
        for section in SECTIONS:
            sec = self.section(section)
            out[section] = {f.name: _plain(getattr(sec, f.name)) for f in fields(sec)}
        return out


def _plain(v: Any) -> Any:
    """A value as TOML holds it: tuples as lists, bases as tables."""
    if isinstance(v, Base):
        return {"name": v.name, "row": v.row, "col": v.col, "drones": v.drones}
    from pyroswarm.fire.sb40 import FuelMoisture

    if isinstance(v, FuelMoisture):
        return (
            v.name
            if v.name != "custom"
            else dict(
                zip(("one_hour", "ten_hour", "hundred_hour", "live_herbaceous", "live_woody"), v.as_tuple, strict=True)
            )
        )
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def values_path(scn: Scenario) -> Path | None:
    """The file of `landscape.values`: as written if absolute, else relative to the scenario file's own
    folder (not the working folder), so a scenario and its values grid move together. None if unset."""
    v = scn.landscape.values
    if v is None:
        return None
    p = Path(v).expanduser()
    return p if p.is_absolute() else Path(scn.path).parent / p


def instance_path(scn: Scenario) -> str | Path | None:
    """The folder of `landscape.instance`: a bundled instance's bare name stays that instance (a folder
    of the same name in the working folder never shadows it; write ./NAME for such a folder); any
    other value is a path, as written if absolute, else relative to the scenario file's own folder.
    None without an instance."""
    from pyroswarm.fire.landscape import BUNDLED, BUNDLED_SB40

    inst = scn.landscape.instance
    if inst is None:
        return None
    if inst in BUNDLED + BUNDLED_SB40:
        return inst
    p = Path(inst).expanduser()
    return p if p.is_absolute() else Path(scn.path).parent / p


def weather_path(scn: Scenario, instance_folder: Path | None) -> Path | None:
    """The file of `weather.file`: as written if absolute; else relative to the scenario file's own
    folder, or to the instance folder as Cell2Fire names them (`Weathers/Weather5.csv`). Where both
    hold such a file (different files), an InputError: the scenario must say which. None if unset;
    the scenario's folder's path, whether it exists or not, when neither holds one."""
    wf = scn.weather.file
    if wf is None:
        return None
    p = Path(wf).expanduser()
    if p.is_absolute():
        return p
    mine = Path(scn.path).parent / p
    theirs = instance_folder / p if instance_folder is not None else None
    if theirs is not None and theirs.exists():
        if mine.exists() and mine.resolve() != theirs.resolve():
            raise InputError(
                f"{scn.path}: weather.file {wf!r} names two files, {mine} (beside the scenario) and "
                f"{theirs} (in the instance); give an absolute path or rename one"
            )
        return theirs
    return mine


def scenario_inputs(scn: Scenario) -> list[Path]:
    """The files and folders a scenario reads (its own file, the instance folder, the weather and values
    files): an output may not be, hold or lie inside any of them (`pyroswarm.outputs`)."""
    from pyroswarm.fire.landscape import BUNDLED, BUNDLED_SB40, bundled_instance_dir

    found = [Path(scn.path)]
    inst = instance_path(scn)
    folder = None
    if inst is not None:
        folder = bundled_instance_dir(inst) if inst in BUNDLED + BUNDLED_SB40 else Path(inst)
        found.append(folder)
    wf = weather_path(scn, folder)
    if wf is not None and wf.exists():
        found.append(wf)
    grid = values_path(scn)
    if grid is not None:
        found.append(Path(grid))
    return [p for p in found if p.exists()]


def with_lookahead(scn: Scenario, lookahead: str | None) -> Scenario:
    """The scenario with objective.lookahead replaced (None: as it is)."""
    if lookahead is None:
        return scn
    if lookahead not in LOOKAHEADS:
        raise InputError(f"--lookahead: expected one of {', '.join(LOOKAHEADS)}, got {lookahead!r}")
    return replace(scn, objective=replace(scn.objective, lookahead=lookahead))


def _did_you_mean(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _found(value: Any) -> str:
    return (
        f"{type(value).__name__} {value!r}"
        if not isinstance(value, (int, float)) or isinstance(value, bool)
        else repr(value)
    )


def _range_text(meta: dict, integer: bool) -> str:
    lo, hi = meta["lo"], meta["hi"]
    if lo is None:
        return "an integer" if integer else "a finite number"
    if integer:
        return f"an integer in {lo}..{hi}"
    left = "(" if meta["open_lo"] else "["
    right = ")" if meta["open_hi"] else "]"
    return f"a number in {left}{lo:g}, {hi:g}{right}"


def _printable(where: str, value: str) -> str:
    """`value` if every character is printable: a newline, tab, escape or other control or format
    character in a name would break the one-line messages and the scenario.toml a run writes."""
    bad = next((c for c in value if not c.isprintable()), None)
    if bad is not None:
        raise InputError(f"{where}: expected printable text, got {value!r} (character U+{ord(bad):04X})")
    return value


def _shown(key: str) -> str:
    """A key as messages show it: as written, or quoted with escapes if it holds unprintable characters."""
    return key if key.isprintable() else repr(key)


def _int(where: str, value: Any, what: str = "an integer") -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{where}: expected {what}, got {_found(value)}")
    return value


def _parse(where: str, value: Any, meta: dict) -> Any:
    """One key's value, checked against its kind and range."""
    kind = meta["kind"]
    hint = f" ({meta['hint']})" if meta["hint"] else ""
    if kind == "moisture":
        from pyroswarm.fire.sb40 import parse_moisture

        return parse_moisture(value, where)
    if kind in ("str", "str?"):
        if not isinstance(value, str):
            raise InputError(f"{where}: expected a string, got {_found(value)}")
        if kind == "str?" and not value.strip():  # an empty instance or file path names the working folder
            raise InputError(f"{where}: expected a non-empty string, got {value!r}")
        return _printable(where, value)
    if kind == "strs":
        if not isinstance(value, list) or not value or not all(isinstance(x, str) for x in value):
            raise InputError(f"{where}: expected a non-empty list of strings, got {_found(value)}")
        return tuple(_printable(where, x) for x in value)
    if kind == "cells":
        if not isinstance(value, list) or not value:
            raise InputError(f"{where}: expected a non-empty list of cell ids, got {_found(value)}")
        ids = tuple(_int(where, c, "integer cell ids (1-based)") for c in value)
        if min(ids) < 1:
            raise InputError(f"{where}: cell ids are 1-based, got {min(ids)}")
        dup = sorted({c for c in ids if ids.count(c) > 1})
        if dup:
            raise InputError(f"{where}: cell {dup[0]} is given twice")
        return ids
    if kind == "rc":
        if not isinstance(value, list) or not value:
            raise InputError(f"{where}: expected a non-empty list of [row, col] pairs, got {_found(value)}")
        pairs = []
        for pair in value:
            if not (
                isinstance(pair, list)
                and len(pair) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in pair)
            ):
                raise InputError(f"{where}: expected [[row, col], ...] of integers, got {pair!r}")
            if min(pair) < 0:
                raise InputError(f"{where}: rows and columns count from 0, got {pair!r}")
            pairs.append((pair[0], pair[1]))
        dup = [p for p in pairs if pairs.count(p) > 1]
        if dup:
            raise InputError(f"{where}: cell {list(dup[0])} is given twice")
        return tuple(pairs)
    integer = kind == "int"
    if integer:
        v: Any = _int(where, value)
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{where}: expected a number, got {_found(value)}")
        v = float(value)
        if not math.isfinite(v):
            raise InputError(f"{where}: expected {_range_text(meta, False)}{hint}, got {value!r}")
    if meta["probability"] and not 0.0 < v < 1.0:
        raise InputError(f"{where}: expected a number in (0, 1), got {value!r}")
    lo, hi = meta["lo"], meta["hi"]
    if lo is not None:
        below = v <= lo if meta["open_lo"] else v < lo
        above = v >= hi if meta["open_hi"] else v > hi
        if below or above:
            raise InputError(f"{where}: expected {_range_text(meta, integer)}{hint}, got {value!r}")
    return v


def bundled_scenarios() -> dict[str, Path]:
    root = Path(str(resources.files("pyroswarm") / "scenarios"))
    return {p.stem: p for p in sorted(root.glob("*.toml"))} if root.is_dir() else {}


def _read(name_or_path: str | Path) -> tuple[Path, dict]:
    text = str(name_or_path)
    if not text.strip():
        raise InputError("scenario: expected a file path or a bundled scenario name, got an empty string")
    path = Path(text)
    if not path.exists():
        bundled = bundled_scenarios()
        if text not in bundled:
            raise InputError(
                f"scenario {text!r}: no such file and no bundled scenario of that name{_did_you_mean(text, bundled)}"
            )
        path = bundled[text]
    from pyroswarm.fire.io import TOML_BYTES, read_input_text

    # a regular file only (a named pipe would block, a device never end), a byte order mark dropped
    body = read_input_text(path, "a scenario TOML file", TOML_BYTES)
    try:
        return path, tomllib.loads(body)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise InputError(
            f"{path}: arrays or inline tables nested too deeply to read (no scenario key nests more than two levels)"
        ) from None


def _bases(path: Path, value: Any) -> tuple[Base, ...]:
    where = f"{path}: fleet.bases"
    if not isinstance(value, list) or not value:
        got = "none" if value == () else _found(value)
        raise InputError(f"{where}: expected at least one [[fleet.bases]] table, got {got}")
    out: list[Base] = []
    for k, b in enumerate(value):
        at = f"{where}[{k}]"
        if not isinstance(b, dict):
            raise InputError(f"{at}: expected a table with name, row, col, drones, got {_found(b)}")
        for key in b:
            if key not in BASE_KEYS:
                raise InputError(f"{at}: unknown key {_shown(key)}{_did_you_mean(key, BASE_KEYS)}")
        for key in BASE_KEYS:
            if key not in b:
                raise InputError(f"{at}.{key}: required key is missing")
        if not isinstance(b["name"], str) or not b["name"].strip():
            raise InputError(f"{at}.name: expected a non-empty string, got {_found(b['name'])}")
        _printable(f"{at}.name", b["name"])
        row, col, drones = (_int(f"{at}.{key}", b[key]) for key in ("row", "col", "drones"))
        if row < 0 or col < 0:
            raise InputError(f"{at}: rows and columns count from 0, got row {row}, col {col}")
        if not 0 <= drones <= 10000:
            raise InputError(f"{at}.drones: expected an integer in 0..10000, got {drones}")
        for other in out:
            if other.name == b["name"]:
                raise InputError(f"{at}.name: base {b['name']!r} is named twice (names must be unique)")
            if (other.row, other.col) == (row, col):
                raise InputError(
                    f"{at}: bases {other.name!r} and {b['name']!r} are both at row {row}, col {col} "
                    f"(merge them into one base)"
                )
        out.append(Base(b["name"], row, col, drones))
    return tuple(out)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file, or a bundled scenario by name."""
    path, raw = _read(name_or_path)
    sections: dict[str, Any] = {}
    for section, cls in SECTIONS.items():
        src = raw if section == "" else raw.get(section, {})
        if section and not isinstance(src, dict):
            raise InputError(f"{path}: [{section}] must be a table, got {_found(src)}")
        names = {f.name for f in fields(cls)}
        allowed = names | (set(SECTIONS) - {""} if section == "" else set())
        for key in src:
            if key not in allowed:
                raise InputError(
                    f"{path}: unknown key {(section + '.') if section else ''}{_shown(key)}"
                    f"{_did_you_mean(key, allowed)}"
                )
        kw = {}
        for f in fields(cls):
            if f.name not in src:
                continue
            where = f"{path}: {section + '.' if section else ''}{f.name}"
            kw[f.name] = (
                _bases(path, src[f.name]) if f.metadata["kind"] == "bases" else _parse(where, src[f.name], f.metadata)
            )
        if section == "fleet" and "bases" not in kw:
            kw["bases"] = _bases(path, ())
        if section == "landscape" and kw.get("fuel_system") == "sb40" and "fuel_types" not in kw:
            from pyroswarm.fire.sb40 import GENERATOR_TYPES

            kw["fuel_types"] = GENERATOR_TYPES
        sections[ATTR.get(section, section)] = cls(**kw)
    scn = Scenario(path=str(path), **sections)
    _check_consistency(
        path, scn, {sec: set(raw.get(sec, {})) if isinstance(raw.get(sec), dict) else set() for sec in SECTIONS if sec}
    )
    return scn


GENERATOR_KEYS = (
    "rows",
    "cols",
    "cell_size_m",
    "fuel_types",
    "nonfuel_fraction",
    "relief_m",
    "seed",
    "communities",
    "community_cells",
    "community_value",
    "community_rc",
)
CONSTANT_WEATHER_KEYS = ("ffmc", "bui")


def _check_consistency(path: Path, s: Scenario, given: dict[str, set[str]]) -> None:
    """Rules between keys and sections. `given`: the keys the file sets, per section (a key that
    would be ignored is an error, not a silent no-op)."""
    g = s.general
    if not NAME_RE.fullmatch(g.name):  # (match's $ would let a trailing newline through)
        raise InputError(
            f"{path}: name: expected letters, digits, '.', '_' or '-' (it names output folders), got {g.name!r}"
        )
    steps = g.detection_delay_minutes / g.slot_minutes
    if abs(steps - round(steps)) > 1e-9:
        raise InputError(
            f"{path}: detection_delay_minutes ({g.detection_delay_minutes:g}) must be a multiple of "
            f"slot_minutes ({g.slot_minutes:g})"
        )
    lv = s.landscape
    from pyroswarm.fire.landscape import FUEL_SYSTEMS

    if lv.fuel_system not in FUEL_SYSTEMS:
        raise InputError(
            f"{path}: landscape.fuel_system: expected one of {', '.join(map(repr, FUEL_SYSTEMS))}, got "
            f"{lv.fuel_system!r}{_did_you_mean(lv.fuel_system, FUEL_SYSTEMS)}"
        )
    if lv.fuel_system != "sb40" and "fuel_moisture" in given["weather"]:
        raise InputError(
            f'{path}: weather.fuel_moisture applies to landscape.fuel_system = "sb40" only (FBP takes '
            f"its moisture from FFMC and BUI)"
        )
    if (lv.instance is None) == (lv.generator is None):
        raise InputError(f"{path}: landscape: give exactly one of instance or generator")
    if lv.instance is not None:
        for key in GENERATOR_KEYS:
            if key in given["landscape"]:
                raise InputError(
                    f"{path}: landscape.{key} applies to a generated landscape only, and instance is "
                    f"set (its files give the grid)"
                )
    if lv.generator is not None:
        if lv.generator != "patchy":
            raise InputError(f"{path}: landscape.generator: expected 'patchy', got {lv.generator!r}")
        from pyroswarm.fire.landscape import parse_fuel_name
        from pyroswarm.fire.sb40 import code_of_name

        for ft in lv.fuel_types:
            try:
                code_of_name(ft) if lv.fuel_system == "sb40" else parse_fuel_name(ft)
            except KeyError:
                expected = (
                    "Scott & Burgan names like GR2, SH5, TL3, or Anderson's FM1 .. FM13"
                    if lv.fuel_system == "sb40"
                    else "FBP names like C-2, O-1a, M-1 (50 PC)"
                )
                system = "Scott & Burgan" if lv.fuel_system == "sb40" else "FBP"
                raise InputError(
                    f"{path}: landscape.fuel_types: unknown {system} fuel type {ft!r} (expected {expected})"
                ) from None
        if (
            lv.community_rc is not None
            and "communities" in given["landscape"]
            and lv.communities != len(lv.community_rc)
        ):
            raise InputError(
                f"{path}: landscape.communities ({lv.communities}) must be the number of "
                f"landscape.community_rc cells ({len(lv.community_rc)}), or left out"
            )
    w = s.weather
    if w.file is not None and (w.ws_kmh is not None or w.wd_deg is not None):
        raise InputError(
            f"{path}: weather: give file, or ws_kmh and wd_deg for constant weather, not both "
            f"(the file would override the wind)"
        )
    for key in CONSTANT_WEATHER_KEYS:
        if w.file is not None and key in given["weather"]:
            raise InputError(
                f"{path}: weather.{key} applies to constant weather only, and file is set (its rows give {key.upper()})"
            )
    if w.file is None and (w.ws_kmh is None or w.wd_deg is None):
        raise InputError(f"{path}: weather: give file, or ws_kmh and wd_deg for constant weather")
    ig = s.ignition
    if (ig.cells is None) == (ig.rc is None):
        raise InputError(f"{path}: ignition: give exactly one of cells or rc")
    o = s.objective
    if o.lookahead not in LOOKAHEADS:
        raise InputError(
            f"{path}: objective.lookahead: expected one of {', '.join(map(repr, LOOKAHEADS))}, got {o.lookahead!r}"
        )
    if s.delivery.mean_minutes >= g.slot_minutes:
        raise InputError(
            f"{path}: delivery.mean_minutes ({s.delivery.mean_minutes:g}) must be below slot_minutes "
            f"({g.slot_minutes:g}): no drop would fit in a slot"
        )


def _toml_value(v, digits: int | None = None) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, digits) for x in v) + "]"
    if isinstance(v, dict):  # an inline table (weather.fuel_moisture's fractions)
        return "{ " + ", ".join(f"{k} = {_toml_value(x, digits)}" for k, x in v.items()) + " }"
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
        lines += ["", f"[{section}]"] + [
            f"{k} = {_toml_value(v, digits)}" for k, v in keys.items() if v is not None and k != "bases"
        ]
        if section == "fleet":
            for b in bases:
                lines += ["[[fleet.bases]]"] + [f"{k} = {_toml_value(v, digits)}" for k, v in b.items()]
    return "\n".join(lines) + "\n"


def scenario_toml(scn: Scenario, comment: str = "") -> str:
    """The resolved scenario as a file that loads back to the same values: every key, defaults
    included; a landscape folder given by path is written as an absolute path (a bundled instance
    keeps its name), so the file works from any folder."""
    values = scn.values()
    inst = values["landscape"].get("instance")
    grid = values_path(scn)
    if grid is not None:  # read from the scenario's folder: written in full, so the copy reads the same file
        values["landscape"]["values"] = str(grid.resolve())
    folder = None
    if inst is not None:  # keys that do not apply are left out (the file would not load back otherwise)
        from pyroswarm.fire.landscape import BUNDLED, BUNDLED_SB40, bundled_instance_dir

        ip = instance_path(scn)
        folder = bundled_instance_dir(inst) if ip == inst and inst in BUNDLED + BUNDLED_SB40 else Path(ip)
        values["landscape"] = {
            "instance": inst if ip == inst else str(Path(ip).resolve()),
            "values": values["landscape"]["values"],
            "fuel_system": values["landscape"]["fuel_system"],
        }
    if values["weather"]["file"] is not None:
        wp = weather_path(scn, folder)
        # one named in the instance folder stays so (the instance is written in full); any other in full
        inside = (
            folder is not None
            and not Path(values["weather"]["file"]).is_absolute()
            and (folder / values["weather"]["file"]).exists()
            and wp == folder / values["weather"]["file"]
        )
        values["weather"] = {
            "file": values["weather"]["file"] if inside else str(wp.resolve()),
            "fuel_moisture": values["weather"]["fuel_moisture"],
        }
    where = Path(scn.path).name
    return toml_text(
        values,
        values["fleet"]["bases"],
        comment or f"scenario {scn.name} ({where}) as resolved, every default written out",
    )
