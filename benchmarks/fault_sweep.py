"""Fault and bad-input sweep: the commands a careless user, a full disk or a signal can throw at
pyroswarm, each run as a whole process, judged clean or not, for this checkout and optionally for
another one side by side (its `src/` folder, imported with PYTHONPATH).

    python benchmarks/fault_sweep.py                      # this checkout
    python benchmarks/fault_sweep.py --vs /path/to/other  # and another checkout, probe by probe

Clean means: no hang (every probe has a time bound), no traceback, the exit code expected (2 bad
input, 3 solver, 130 signal, 0 where the input is fine), one error line, and every file the probe
put down before the command still there with the same bytes. Probes that would replace a real
device are never run: special files are FIFOs and sockets made in a scratch folder.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PROBES: list = []


def probe(group: str):
    def add(fn):
        PROBES.append((group, fn.__name__, fn))
        return fn

    return add


class Ctx:
    """One probe's scratch folder, the checkout under test, and the command runner."""

    def __init__(self, src: Path, root: Path):
        self.src, self.root = src, root
        self.env = {**os.environ, "PYTHONPATH": str(src), "PYTHONDONTWRITEBYTECODE": "1"}

    def instance(self, name="Sub20x20") -> Path:
        dst = self.root / name
        if not dst.exists():
            shutil.copytree(self.src / "pyroswarm" / "fire" / "instances" / name, dst)
        return dst

    def scenario(self, text_edit=lambda t: t, name="s.toml", base="forest20-c") -> Path:
        text = (self.src / "pyroswarm" / "scenarios" / f"{base}.toml").read_text()
        p = self.root / name
        p.write_text(text_edit(text))
        return p

    def popen(self, *args, env=None, **kw):
        return subprocess.Popen(
            [sys.executable, "-m", "pyroswarm", *map(str, args)],
            cwd=self.root,
            env={**self.env, **(env or {})},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            **kw,
        )

    def run(self, *args, timeout=60.0, env=None, stdin=None):
        def limit():  # a runaway read must not take the machine's memory
            import resource

            resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))

        t0 = time.perf_counter()
        p = self.popen(*args, env=env, preexec_fn=limit)
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
            return None, out, err, time.perf_counter() - t0
        return p.returncode, out, err, time.perf_counter() - t0


def snapshot(folder: Path) -> dict:
    return {
        str(p.relative_to(folder)): (
            p.read_bytes() if p.is_file() and not p.is_fifo() and not p.is_socket() else p.stat().st_mode
        )
        for p in sorted(folder.rglob("*"))
    }


def one_error(rc, err, codes=(2,)) -> str | None:
    """None if the outcome is a clean one-line error with an expected code, else what was wrong."""
    if rc is None:
        return "hung (killed at the time bound)"
    if "Traceback" in err:
        return f"traceback: {err.strip().splitlines()[-1][:120]}"
    if rc not in codes:
        return f"exit {rc}, expected {'/'.join(map(str, codes))}"
    lines = [line for line in err.splitlines() if "error" in line.lower()]
    if len(lines) != 1:
        return f"{len(lines)} error lines"
    return None


SIM = ["simulate", "--hours", "1", "--ignition", "95"]


# -- data loss -------------------------------------------------------------------------------------
def _user_folder(ctx: Ctx) -> Path:
    f = ctx.root / "mine"
    (f / ".git").mkdir(parents=True)
    (f / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (f / "notes.txt").write_text("field notes")
    return f


def _kept(ctx, folder, argv, codes=(2,)):
    before = snapshot(folder)
    rc, _, err, _ = ctx.run(*argv)
    bad = one_error(rc, err, codes)
    if snapshot(folder) != before:
        return "files deleted or changed"
    return bad


@probe("data loss")
def run_out_user_folder(ctx):
    f = _user_folder(ctx)
    return _kept(ctx, f, ["run", "--scenario", "forest20-c", "--planner", "greedy", "--out", f])


@probe("data loss")
def simulate_out_user_folder(ctx):
    f = _user_folder(ctx)
    return _kept(ctx, f, SIM + ["--instance", "Sub20x20", "--out", f])


@probe("data loss")
def bench_out_user_folder(ctx):
    f = _user_folder(ctx)
    return _kept(
        ctx,
        f,
        ["bench", "--scenarios", "forest20-c", "--planners", "none", "--seeds", "1", "--workers", "1", "--out", f],
    )


@probe("data loss")
def run_out_working_folder(ctx):
    (ctx.root / "mine.txt").write_text("mine")
    return _kept(ctx, ctx.root, ["run", "--scenario", "forest20-c", "--planner", "greedy", "--out", "."])


@probe("data loss")
def run_out_the_instance_it_reads(ctx):
    inst = ctx.instance()
    scn = ctx.scenario(lambda t: t.replace('instance = "Sub20x20"', f'instance = "{inst}"'))
    return _kept(ctx, inst, ["run", "--scenario", scn, "--planner", "greedy", "--out", inst])


@probe("data loss")
def simulate_out_the_instance_it_reads(ctx):
    inst = ctx.instance()
    return _kept(ctx, inst, SIM + ["--instance", inst, "--out", inst])


@probe("data loss")
def bench_out_the_folder_of_its_scenarios(ctx):
    d = ctx.root / "scen"
    d.mkdir()
    scn = d / "mine.toml"
    scn.write_text((ctx.src / "pyroswarm" / "scenarios" / "forest20-c.toml").read_text())
    return _kept(
        ctx, d, ["bench", "--scenarios", scn, "--planners", "none", "--seeds", "1", "--workers", "1", "--out", d]
    )


@probe("data loss")
def nested_outputs_at_once(ctx):
    """A long run writing `o` and a simulate writing `o/sub` at the same time: the second is refused."""
    p = ctx.popen(
        "run", "--scenario", "patchy100-eight-fires", "--planner", "mip-ccro", "--time-limit", "5", "--out", "o"
    )
    time.sleep(2.5)
    rc, _, err, _ = ctx.run(*SIM, "--instance", "Sub20x20", "--out", "o/sub")
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=30)
    return one_error(rc, err)


@probe("data loss")
def second_writer_with_another_tmpdir(ctx):
    other = ctx.root / "tmp2"
    other.mkdir()
    p = ctx.popen(
        "run", "--scenario", "patchy100-eight-fires", "--planner", "mip-ccro", "--time-limit", "5", "--out", "o"
    )
    time.sleep(2.5)
    rc, _, err, _ = ctx.run(
        "run", "--scenario", "forest20-c", "--planner", "greedy", "--out", "o", env={"TMPDIR": str(other)}
    )
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=30)
    return one_error(rc, err)


@probe("results kept")
def bench_all_contained_writes_its_report(ctx):
    rc, _, err, _ = ctx.run(
        "bench",
        "--scenarios",
        "forest20-a",
        "--planners",
        "greedy",
        "--seeds",
        "6",
        "--workers",
        "1",
        "--out",
        "b",
        timeout=300,
    )
    if rc != 0 or "Traceback" in err:
        return f"exit {rc}: {err.strip().splitlines()[-1][:100] if err.strip() else ''}"
    return (
        None
        if (ctx.root / "b" / "episodes.csv").exists() and (ctx.root / "b" / "report.html").exists()
        else "episodes.csv or report.html missing"
    )


def _fifo(ctx, name="pipe") -> Path:
    p = ctx.root / name
    os.mkfifo(p)
    return p


@probe("file outputs")
def plan_out_fifo(ctx):
    f = _fifo(ctx)
    rc, _, err, _ = ctx.run("plan", "--scenario", "forest20-c", "--planner", "greedy", "--out", f, timeout=30)
    return one_error(rc, err) or (None if f.is_fifo() else "the FIFO was replaced")


@probe("file outputs")
def dataset_out_fifo(ctx):
    f = _fifo(ctx)
    rc, _, err, _ = ctx.run("dataset", "--environments", "1", "--fires", "1", "--out", f, timeout=60)
    return one_error(rc, err) or (None if f.is_fifo() else "the FIFO was replaced")


@probe("file outputs")
def plan_out_socket(ctx):
    d = Path(tempfile.mkdtemp(prefix="ps"))
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(d / "s"))
    s.close()
    rc, _, err, _ = ctx.run("plan", "--scenario", "forest20-c", "--planner", "greedy", "--out", d / "s", timeout=30)
    ok = (d / "s").is_socket()
    shutil.rmtree(d, ignore_errors=True)
    return one_error(rc, err) or (None if ok else "the socket was replaced")


# -- whole swaps -----------------------------------------------------------------------------------
@probe("whole swaps")
def simulate_rerun_leaves_no_old_gifs(ctx):
    runs = ctx.root / "runs.csv"
    runs.write_text("ignition,weather\n95,Weather.csv\n96,Weather.csv\n97,Weather.csv\n")
    rc1, *_ = ctx.run("simulate", "--instance", "Sub20x20", "--hours", "2", "--runs", runs, "--gif", "--out", "o")
    rc2, *_ = ctx.run(*SIM, "--instance", "Sub20x20", "--out", "o")
    if (rc1, rc2) != (0, 0):
        return f"exits {rc1}, {rc2}"
    return "old Animation2/3.gif beside the new run" if (ctx.root / "o" / "Animations").exists() else None


@probe("whole swaps")
def kill9_staging_is_cleared_by_the_next_run(ctx):
    p = ctx.popen("simulate", "--instance", "Sub40x40", "--hours", "7", "--runs", _big_runs(ctx), "--out", "o")
    time.sleep(2.0)
    p.kill()
    p.communicate()
    rc, *_ = ctx.run(*SIM, "--instance", "Sub20x20", "--out", "o")
    left = [x.name for x in ctx.root.iterdir() if x.name.startswith(".o.")]
    return f"exit {rc}" if rc != 0 else (f"left behind: {left}" if left else None)


def _big_runs(ctx) -> Path:
    runs = ctx.root / "big.csv"
    runs.write_text("ignition,weather\n" + "".join(f"{1065 + (k % 7)},Weather.csv\n" for k in range(3000)))
    return runs


# -- hangs and tracebacks --------------------------------------------------------------------------
def _instance_fault(ctx, edit, codes=(2,), timeout=20.0):
    inst = ctx.instance()
    edit(inst)
    rc, _, err, _ = ctx.run(*SIM, "--instance", inst, "--out", "o", timeout=timeout)
    if codes == (0,):  # an input that must be accepted
        return None if rc == 0 and "Traceback" not in err else f"exit {rc}: {err.strip()[-120:]}"
    bad = one_error(rc, err, codes)
    return bad or ("an output was written" if (ctx.root / "o").exists() and codes == (2,) else None)


def _fifo_for(name):
    def edit(inst):
        (inst / name).unlink()
        os.mkfifo(inst / name)

    return edit


for _name in ("Forest.asc", "Weather.csv", "fbp_lookup_table.csv", "Data.csv"):
    probe("special files")(lambda ctx, n=_name: _instance_fault(ctx, _fifo_for(n)))
    PROBES[-1] = (PROBES[-1][0], f"fifo_as_{_name}", PROBES[-1][2])


@probe("special files")
def fifo_as_runs_csv(ctx):
    f = _fifo(ctx, "runs.csv")
    rc, _, err, _ = ctx.run("simulate", "--instance", "Sub20x20", "--hours", "1", "--runs", f, "--out", "o", timeout=20)
    return one_error(rc, err)


@probe("special files")
def fifo_as_scenario_file(ctx):
    f = _fifo(ctx, "s.toml")
    rc, _, err, _ = ctx.run("run", "--scenario", f, "--planner", "greedy", "--out", "o", timeout=20)
    return one_error(rc, err)


@probe("special files")
def fifo_as_weather_file_of_a_scenario(ctx):
    _fifo(ctx, "w.csv")
    scn = ctx.scenario(name="s.toml", base="sub40-east-wind")
    text = scn.read_text()
    import re

    text = re.sub(r"\[weather\][^\[]*", f'[weather]\nfile = "{ctx.root / "w.csv"}"\n\n', text, count=1)
    scn.write_text(text)
    rc, _, err, _ = ctx.run("run", "--scenario", scn, "--planner", "greedy", "--out", "o", timeout=20)
    return one_error(rc, err)


@probe("special files")
def dev_zero_as_weather(ctx):
    rc, _, err, _ = ctx.run(*SIM, "--instance", "Sub20x20", "--weather", "/dev/zero", "--out", "o", timeout=30)
    return one_error(rc, err)


def _header(key, value):
    def edit(inst):
        lines = (inst / "Forest.asc").read_text().splitlines()
        lines = [f"{key} {value}" if line.lower().startswith(key) else line for line in lines]
        (inst / "Forest.asc").write_text("\n".join(lines) + "\n")

    return edit


for _k, _v in (
    ("ncols", "nan"),
    ("nrows", "inf"),
    ("cellsize", "nan"),
    ("cellsize", "inf"),
    ("cellsize", "1e300"),
    ("xllcorner", "nan"),
):
    probe("headers")(lambda ctx, k=_k, v=_v: _instance_fault(ctx, _header(k, v)))
    PROBES[-1] = (PROBES[-1][0], f"header_{_k}_{_v}", PROBES[-1][2])


@probe("headers")
def nan_in_grid_body(ctx):
    def edit(inst):
        lines = (inst / "Forest.asc").read_text().splitlines()
        parts = lines[8].split()
        parts[3] = "nan"
        lines[8] = " ".join(parts)
        (inst / "Forest.asc").write_text("\n".join(lines) + "\n")

    return _instance_fault(ctx, edit)


@probe("headers")
def bom_before_forest_header(ctx):
    def edit(inst):
        (inst / "Forest.asc").write_bytes(b"\xef\xbb\xbf" + (inst / "Forest.asc").read_bytes())

    return _instance_fault(ctx, edit, codes=(0,))


@probe("headers")
def bom_before_scenario(ctx):
    scn = ctx.scenario()
    scn.write_bytes(b"\xef\xbb\xbf" + scn.read_bytes())
    rc, _, err, _ = ctx.run("run", "--scenario", scn, "--planner", "greedy", "--out", "o")
    return one_error(rc, err, (0,)) if rc != 0 else None


@probe("headers")
def toml_nested_20000_deep(ctx):
    p = ctx.root / "deep.toml"
    p.write_text("x = " + "[" * 20000 + "]" * 20000 + "\n")
    rc, _, err, _ = ctx.run("run", "--scenario", p, "--planner", "greedy", "--out", "o")
    return one_error(rc, err)


def _scenario_value(ctx, old, new, planner="greedy", codes=(2,)):
    scn = ctx.scenario(lambda t: t.replace(old, new))
    if new not in scn.read_text():
        return f"probe broken: {old!r} not in the scenario"
    rc, _, err, _ = ctx.run("plan", "--scenario", scn, "--planner", planner, "--time-limit", "10")
    return one_error(rc, err, codes)


def _line_of(ctx, key, base="forest20-c"):
    text = (ctx.src / "pyroswarm" / "scenarios" / f"{base}.toml").read_text()
    return next(line for line in text.splitlines() if line.startswith(key))


@probe("arithmetic")
def risk_5e_324(ctx):
    return _scenario_value(ctx, _line_of(ctx, "risk"), "risk = 5e-324", "mip-ccro", (2, 3))


@probe("arithmetic")
def speed_1e_300(ctx):
    return _scenario_value(ctx, _line_of(ctx, "speed_m_per_min"), "speed_m_per_min = 1e-300", "mip-ccro", (2, 3))


@probe("arithmetic")
def kw_per_drop_1e_300(ctx):
    """Inside the old documented range; overflowed the drop count, so `none` 'extinguished' the fire."""
    scn = ctx.scenario(
        lambda t: t.replace(_line_of(ctx, "intensity_kw_per_m_per_drop"), "intensity_kw_per_m_per_drop = 1e-300")
    )
    rc, _, err, _ = ctx.run("run", "--scenario", scn, "--planner", "none", "--out", "o")
    if rc == 0:
        s = json.loads((ctx.root / "o" / "summary.json").read_text())
        return "planner none extinguished the fire" if s["extinguished"] else None
    return one_error(rc, err)


@probe("arithmetic")
def base_name_with_newline(ctx):
    scn = ctx.scenario(lambda t: t.replace('name = "NW"', 'name = "N\\nW"', 1))
    if "N\\nW" not in scn.read_text():
        return "probe broken: no base named NW"
    rc, _, err, _ = ctx.run("run", "--scenario", scn, "--planner", "greedy", "--out", "o")
    if rc == 0:
        rc2, _, err2, _ = ctx.run(
            "run", "--scenario", ctx.root / "o" / "scenario.toml", "--planner", "greedy", "--out", "o2"
        )
        return None if rc2 == 0 else "the run's scenario.toml does not load back"
    return one_error(rc, err)


# -- silent meaning changes ------------------------------------------------------------------------
def _csv_edit(name, fn):
    def edit(inst):
        p = inst / name
        p.write_text(fn(p.read_text()))

    return edit


@probe("silent changes")
def duplicate_lookup_code(ctx):
    return _instance_fault(ctx, _csv_edit("fbp_lookup_table.csv", lambda t: t + t.splitlines()[1] + "\n"))


@probe("silent changes")
def lookup_code_2_9(ctx):
    def fn(t):
        lines = t.splitlines()
        first = lines[1].split(",")
        first[0] = first[0] + ".9"
        lines[1] = ",".join(first)
        return "\n".join(lines) + "\n"

    return _instance_fault(ctx, _csv_edit("fbp_lookup_table.csv", fn))


def _data_value(column, value):
    def fn(t):
        lines = t.splitlines()
        head = [h.strip().lower() for h in lines[0].split(",")]
        j = head.index(column)
        for i in range(1, len(lines)):
            cells = lines[i].split(",")
            cells[j] = value
            lines[i] = ",".join(cells)
        return "\n".join(lines) + "\n"

    return _csv_edit("Data.csv", fn)


for _c, _v in (("ps", "-80"), ("ps", "inf"), ("ps", "nan"), ("gfl", "-1"), ("cur", "250"), ("lat", "999")):
    probe("silent changes")(lambda ctx, c=_c, v=_v: _instance_fault(ctx, _data_value(c, v)))
    PROBES[-1] = (PROBES[-1][0], f"data_csv_{_c}_{_v}", PROBES[-1][2])


def _narrow_elevation(inst):
    lines = (inst / "elevation.asc").read_text().splitlines()
    head = [f"ncols {int(line.split()[1]) - 1}" if line.lower().startswith("ncols") else line for line in lines[:6]]
    body = [" ".join(line.split()[:-1]) for line in lines[6:] if line.strip()]
    (inst / "elevation.asc").write_text("\n".join(head + body) + "\n")


@probe("silent changes")
def elevation_of_another_shape_read(ctx):
    """Without Data.csv the grid is read: another shape is an error."""
    return _instance_fault(ctx, lambda inst: (_narrow_elevation(inst), (inst / "Data.csv").unlink()))


@probe("silent changes")
def elevation_of_another_shape_unread(ctx):
    """Data.csv gives the elevations: the grid is not read, but it must be named, not skipped silently."""
    inst = ctx.instance()
    _narrow_elevation(inst)
    rc, _, err, _ = ctx.run(*SIM, "--instance", inst, "--out", "o")
    if rc != 0:
        return f"exit {rc}"
    return (
        None
        if any("elevation.asc" in line and "ignored" in line for line in err.splitlines())
        else "not named on stderr"
    )


@probe("silent changes")
def weather_wd_720(ctx):
    def fn(t):
        lines = t.splitlines()
        head = [h.strip().upper() for h in lines[0].split(",")]
        j = head.index("WD")
        cells = lines[1].split(",")
        cells[j] = "720"
        lines[1] = ",".join(cells)
        return "\n".join(lines) + "\n"

    return _instance_fault(ctx, _csv_edit("Weather.csv", fn))


@probe("silent changes")
def ignition_95_7(ctx):
    inst = ctx.instance()
    for name in ("Ignitions.csv", "IgnitionPoints.csv"):
        p = inst / name
        if p.exists():
            p.write_text("Year,Ncell\n1,95.7\n")
    rc, _, err, _ = ctx.run("simulate", "--instance", inst, "--hours", "1", "--out", "o")
    return one_error(rc, err)


@probe("silent changes")
def bench_planners_twice(ctx):
    rc, _, err, _ = ctx.run(
        "bench", "--scenarios", "forest20-c", "--planners", "none,none", "--seeds", "1", "--workers", "1", "--out", "b"
    )
    return one_error(rc, err)


@probe("silent changes")
def bench_seed_past_2_32(ctx):
    rc, _, err, _ = ctx.run(
        "bench",
        "--scenarios",
        "forest20-c",
        "--planners",
        "none",
        "--seeds",
        "3",
        "--seed",
        str(2**32 - 2),
        "--workers",
        "1",
        "--out",
        "b",
    )
    return one_error(rc, err)


# -- signals and streams ---------------------------------------------------------------------------
def _signal_after(ctx, sig, after, argv, codes=(130,)):
    p = ctx.popen(*argv)
    time.sleep(after)
    t0 = time.perf_counter()
    p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        return "did not stop within 10 s"
    took = time.perf_counter() - t0
    if p.returncode not in codes:
        return f"exit {p.returncode}, expected {'/'.join(map(str, codes))}"
    if took > 2.0:
        return f"took {took:.1f} s to stop"
    left = [x.name for x in ctx.root.iterdir() if x.name.startswith(".o.")]
    return f"left behind: {left}" if left else None


LONG = ["run", "--scenario", "patchy100-eight-fires", "--planner", "mip-ccro", "--time-limit", "5", "--out", "o"]


@probe("signals")
def sigterm_in_the_first_30_ms(ctx):
    return _signal_after(ctx, signal.SIGTERM, 0.03, LONG)


@probe("signals")
def sighup_during_a_run(ctx):
    return _signal_after(ctx, signal.SIGHUP, 3.0, LONG, (129, 130))


@probe("signals")
def sigterm_during_a_run(ctx):
    return _signal_after(ctx, signal.SIGTERM, 3.0, LONG)


@probe("streams")
def closed_stdout(ctx):
    p = ctx.popen("run", "--list")
    p.stdout.close()
    err = p.stderr.read()
    p.wait(timeout=30)
    if "Traceback" in err:
        return "traceback"
    return None if err.strip() else f"exit {p.returncode} with no message"


@probe("streams")
def cp1252_stdout(ctx):
    rc, _, err, _ = ctx.run("run", "--list", env={"PYTHONIOENCODING": "cp1252"})
    return None if rc == 0 and "Traceback" not in err else f"exit {rc}: {err.strip().splitlines()[-1][:100]}"


@probe("streams")
def strict_json_outputs(ctx):
    rc, *_ = ctx.run("run", "--scenario", "forest20-c", "--planner", "greedy", "--out", "o")
    if rc != 0:
        return f"exit {rc}"

    def refuse(token):
        raise ValueError(token)

    for name in ("summary.json", "episode.geojson"):
        try:
            json.loads((ctx.root / "o" / name).read_text(), parse_constant=refuse)
        except ValueError as exc:
            return f"{name}: {exc}"
    return None


@probe("streams")
def folder_mode_follows_umask(ctx):
    rc, *_ = ctx.run("run", "--scenario", "forest20-c", "--planner", "greedy", "--out", "o")
    mode = (ctx.root / "o").stat().st_mode & 0o777 if rc == 0 else None
    return None if mode == 0o777 & ~_umask() else f"mode {oct(mode) if mode is not None else None}"


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


# -- the Python API --------------------------------------------------------------------------------
API = {
    "gym_scenario_123": "import gymnasium, pyroswarm; gymnasium.make('pyroswarm/FireSwarm-v0', scenario=123)",
    "solve_none": "from pyroswarm.plan import solve; solve(None, 'greedy')",
    "solve_time_limit_nan": (
        "import numpy as np\nfrom pyroswarm.config import load_scenario\n"
        "from pyroswarm.mission import world as W\n"
        "from pyroswarm.plan import solve\n"
        "w = W.build_world(load_scenario('forest20-c')); n = len(w.drone_base)\n"
        "i = W.slot_instance(w, W.ignite(w), np.ones(n), np.ones(n, dtype=bool),"
        " W.default_surrogate())\n"
        "solve(i, 'greedy', time_limit=float('nan'))"
    ),
    "run_episode_seed_text": (
        "from pyroswarm.mission.episode import run_episode\nrun_episode('forest20-c', 'greedy', 'x')"
    ),
}


def _api(code):
    def fn(ctx):
        script = code + "\n"
        wrapped = (
            "from pyroswarm.errors import InputError\ntry:\n"
            + "".join(f"    {line}\n" for line in script.splitlines())
            + "except InputError as e:\n    print('InputError:', e); raise SystemExit(2)\n"
            "raise SystemExit(0)\n"
        )
        p = subprocess.run(
            [sys.executable, "-c", wrapped], cwd=ctx.root, env=ctx.env, capture_output=True, text=True, timeout=60
        )
        if p.returncode == 2:
            return None
        return f"exit {p.returncode}: {(p.stderr.strip().splitlines() or [''])[-1][:100]}"

    return fn


for _n, _c in API.items():
    PROBES.append(("python api", _n, _api(_c)))


def sweep(src: Path) -> dict[str, str | None]:
    results = {}
    for group, name, fn in PROBES:
        root = Path(tempfile.mkdtemp(prefix="pyroswarm-sweep-"))
        try:
            results[f"{group}: {name}"] = fn(Ctx(src, root))
        except Exception as exc:  # a probe that breaks is a finding, not a crash of the sweep
            results[f"{group}: {name}"] = f"probe failed: {type(exc).__name__}: {exc}"
        finally:
            shutil.rmtree(root, ignore_errors=True)
        print(".", end="", flush=True, file=sys.stderr)
    print(file=sys.stderr)
    return results


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vs", metavar="CHECKOUT", help="another checkout to sweep side by side (its src/ is imported)")
    ap.add_argument("-k", metavar="TEXT", help="only probes whose name holds TEXT")
    args = ap.parse_args()
    if args.k:
        PROBES[:] = [p for p in PROBES if args.k in p[1]]
    sides = [("this checkout", REPO / "src")] + ([("--vs", Path(args.vs).resolve() / "src")] if args.vs else [])
    found = {label: sweep(src) for label, src in sides}
    names = list(found["this checkout"])
    width = max(len(n) for n in names)
    print(f"{'probe':<{width}}  " + "  ".join(f"{label:<13}" for label, _ in sides))
    for n in names:
        cells = ["clean" if found[label][n] is None else "NOT CLEAN" for label, _ in sides]
        why = "; ".join(f"{label}: {found[label][n]}" for label, _ in sides if found[label][n] is not None)
        print(f"{n:<{width}}  " + "  ".join(f"{c:<13}" for c in cells) + (f"  ({why})" if why else ""))
    for label, _ in sides:
        clean = sum(v is None for v in found[label].values())
        print(f"{label}: {clean} of {len(names)} probes clean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
