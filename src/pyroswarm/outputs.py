"""Where pyroswarm writes: every command's `--out`, checked, locked, staged and swapped in whole.

The rules, in the order they are checked (each a one-line `InputError` before any work):

- An output folder is replaced only if it is new, empty, or a folder pyroswarm wrote: such a folder
  carries `MANIFEST` (`.pyroswarm-manifest.json`), the list of every file it holds, and holds nothing
  else. A folder with any other file in it is refused, so `--out ~` or `--out .git` lose nothing.
- An output may not be, contain, or lie inside an input of the command (instance folder, scenario
  file, weather file, ...), nor be or contain the working folder.
- File outputs refuse folders, symbolic links and special files (FIFOs, devices, sockets).
- One writer at a time per output, nested paths included: a writer holds an exclusive lock keyed on
  the resolved output path and a shared lock on each of its parent folders, in one machine-wide lock
  folder (not under TMPDIR, so every process sees the same locks). The locks die with their process.
- A folder is written into a hidden staging folder beside it (`.NAME.pyroswarm-staging-PID`), then
  swapped in with two renames while signals are held back. A run killed outright (kill -9) leaves
  its staging behind; the next writer of that output removes it, and puts the earlier result back if
  the kill fell between the two renames.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import stat
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from pyroswarm.errors import InputError

MANIFEST = ".pyroswarm-manifest.json"
MANIFEST_KIND = "pyroswarm output"
_STAGE_TAGS = ("staging", "old", "tmp")
_SHOWN = 3  # foreign files named in a refusal

# resolved output path -> [(descriptor, lock file)], the output's own lock first
_LOCKS: dict[str, list[tuple[int, Path]]] = {}
_STAGING: set[Path] = set()  # staging folders of this process not yet swapped in (removed on release)


def lock_folder() -> Path:
    """The machine-wide folder of lock files: /tmp/pyroswarm-locks where /tmp exists (whatever
    TMPDIR says, so two shells with different TMPDIRs still see each other), else the temp folder."""
    root = Path("/tmp") if os.name == "posix" and os.path.isdir("/tmp") else Path(tempfile.gettempdir())
    folder = root / "pyroswarm-locks"
    if not folder.is_dir():
        try:
            folder.mkdir(exist_ok=True)
            os.chmod(folder, 0o1777)  # sticky and open to all: every user's pyroswarm locks here
        except OSError:
            pass
    return folder


def _resolved(path: str | Path) -> Path:
    return Path(os.path.abspath(Path(path).expanduser())).resolve()


def _lock_file(key: str) -> Path:
    return lock_folder() / f"{hashlib.sha1(key.encode()).hexdigest()[:24]}.lock"


def _flock(key: str, exclusive: bool) -> tuple[int, Path] | None:
    """A non-blocking flock on the lock file of `key`, or None when another process holds a lock
    that conflicts. The file may be removed by a releasing holder between our open and our lock:
    then lock afresh."""
    import fcntl

    lock = _lock_file(key)
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        except PermissionError:  # another user's lock file: reading is enough to flock it
            fd = os.open(lock, os.O_RDONLY)
        try:
            fcntl.flock(fd, (fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH) | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd, lock
        os.close(fd)


def _holder(key: str) -> str:
    try:
        pid = _lock_file(key).read_text(errors="replace").strip()
    except OSError:
        pid = ""
    return f" (pid {pid})" if pid.isdigit() else ""


def lock_output(path: str | Path, option: str = "--out") -> None:
    """Take this process's write lock on an output path, or a one-line InputError when another
    process writes it, a folder holding it, or anything inside it. Kept until `release_outputs`
    (the CLI calls it on exit). One machine only: other machines on a shared file system are not seen."""
    key = str(_resolved(path))
    if key in _LOCKS:
        return
    held: list[tuple[int, Path]] = []
    try:
        own = _flock(key, exclusive=True)
        if own is None:
            raise InputError(
                f"{option} {path}: another pyroswarm process{_holder(key)} is writing it or "
                f"something inside it; wait for it to end or give another {option}"
            )
        held.append(own)
        if os.access(own[1], os.W_OK):
            os.ftruncate(own[0], 0)
            os.pwrite(own[0], str(os.getpid()).encode(), 0)
        for parent in Path(key).parents:
            got = _flock(str(parent), exclusive=False)
            if got is None:
                raise InputError(
                    f"{option} {path}: lies inside {parent}, which another pyroswarm process"
                    f"{_holder(str(parent))} is writing; wait for it to end or give another {option}"
                )
            held.append(got)
    except BaseException:
        for fd, _ in held:
            os.close(fd)
        raise
    _LOCKS[key] = held


def release_outputs(*paths: str | Path) -> None:
    """Drop the output locks this process holds on `paths`, or every one (no paths); with no paths,
    also remove this process's staging folders left by an interrupt."""
    if not paths:
        for tmp in list(_STAGING):
            shutil.rmtree(tmp, ignore_errors=True)
            _STAGING.discard(tmp)
    keys = [str(_resolved(x)) for x in paths] if paths else list(_LOCKS)
    for key in keys:
        held = _LOCKS.pop(key, None)
        if held is None:
            continue
        (fd, lock), *parents = held
        lock.unlink(missing_ok=True)  # while still held, so no one else holds this inode
        os.close(fd)
        for pfd, _ in parents:
            os.close(pfd)


def _input_paths(inputs: Iterable[str | Path | None]) -> list[Path]:
    return [_resolved(p) for p in inputs if p is not None and str(p).strip()]


def _overlap(out: Path, inputs: list[Path], option: str, shown: str) -> None:
    """Refuse an output that is, contains or lies inside an input, or is or contains the working folder."""
    cwd = _resolved(os.getcwd())
    if out == cwd or out in cwd.parents:
        raise InputError(
            f"{option} {shown}: is {'' if out == cwd else 'a folder holding '}the working folder; "
            "give a new folder for the results"
        )
    for inp in inputs:
        if out == inp:
            raise InputError(f"{option} {shown}: is an input of this command; give another path for the results")
        if out in inp.parents:
            raise InputError(
                f"{option} {shown}: holds {inp}, an input of this command; give another path for the results"
            )
        if inp in out.parents:
            raise InputError(f"{option} {shown}: lies inside {inp}, an input of this command; give a path outside it")


def read_manifest(folder: Path) -> set[str] | None:
    """The files a pyroswarm output folder says it holds (paths relative to it, '/'-separated), or
    None if `folder` carries no valid manifest."""
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("kind") != MANIFEST_KIND or not isinstance(data.get("files"), list):
        return None
    return {f for f in data["files"] if isinstance(f, str)}


def _files_under(folder: Path) -> list[str]:
    out = []
    for root, dirs, files in os.walk(folder):
        rel = os.path.relpath(root, folder)
        for name in files + [d for d in dirs if os.path.islink(os.path.join(root, d))]:
            out.append(name if rel == "." else f"{rel}/{name}".replace(os.sep, "/"))
    return sorted(out)


def foreign_files(folder: Path) -> list[str]:
    """Files in `folder` that pyroswarm did not write: every file when there is no manifest, else
    those its manifest does not list. An empty list: the folder may be replaced."""
    listed = read_manifest(folder)
    files = [f for f in _files_under(folder) if f != MANIFEST]
    if listed is None:
        if (folder / MANIFEST).exists():
            files.append(MANIFEST)  # a manifest that does not parse is not ours
        return files
    return [f for f in files if f not in listed]


def _refuse_foreign(p: Path, option: str) -> None:
    extra = foreign_files(p)
    if extra:
        names = ", ".join(extra[:_SHOWN]) + (f" and {len(extra) - _SHOWN} more" if len(extra) > _SHOWN else "")
        raise InputError(
            f"{option} {p}: holds files pyroswarm did not write ({names}); pyroswarm replaces only "
            f"an empty folder or one it wrote (listed in its {MANIFEST}): give a new or empty folder"
        )


def _writable_parent(p: Path, option: str) -> None:
    anc = p.parent
    while not os.path.lexists(anc):
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"{option} {p}: {anc} is a file, so the folder cannot be made")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"{option} {p}: {anc} is not writable")


def _given(path: str | Path, option: str, kind: str) -> Path:
    """The path as given, refused if empty (it would name the working folder) or a symbolic link (a
    swap would replace the link, not what it points to)."""
    text = str(path)
    if not text.strip():
        raise InputError(f"{option}: expected a {kind} path, got an empty string")
    p = Path(text)
    if p.is_symlink():
        raise InputError(f"{option} {p}: is a symbolic link; give the {kind} itself or a new path")
    return p


def check_output_folder(
    path: str | Path, option: str = "--out", lock: bool = True, inputs: Iterable[str | Path | None] = ()
) -> Path:
    """An output folder a command may write (module docstring), checked before any work; with lock,
    locked for this process (`lock_output`) and cleared of stale staging. One InputError otherwise."""
    p = _given(path, option, "folder")
    text = str(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{option} {p}: exists and is not a folder (give a new or existing folder)")
    _writable_parent(p, option)
    _overlap(_resolved(p), _input_paths(inputs), option, text)
    if p.exists():
        if not os.access(p, os.R_OK | os.X_OK):
            raise InputError(f"{option} {p}: is not readable, so pyroswarm cannot tell what it holds")
        _refuse_foreign(p, option)
    if lock:
        lock_output(p, option)
        clean_stale(p)
    return p


def check_output_file(path: str | Path, option: str = "--out", inputs: Iterable[str | Path | None] = ()) -> Path:
    """An output file a command may write, checked before any work: a new path or a regular file
    (never a folder, link, FIFO or device), not an input, under a writable folder; then locked."""
    p = _given(path, option, "file")
    if p.is_dir():
        raise InputError(f"{option} {p}: is a folder, expected a file path")
    if p.exists():
        mode = p.stat().st_mode
        if not stat.S_ISREG(mode):
            kind = (
                "a FIFO"
                if stat.S_ISFIFO(mode)
                else "a device"
                if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                else "a socket"
                if stat.S_ISSOCK(mode)
                else "not a regular file"
            )
            raise InputError(f"{option} {p}: is {kind}, expected a regular file or a new path")
    _writable_parent(p, option)
    out = _resolved(p)
    for inp in _input_paths(inputs):
        if out == inp or inp in out.parents:
            raise InputError(
                f"{option} {p}: is {'an input' if out == inp else 'inside ' + str(inp) + ', an input'} "
                "of this command; give another path for the result"
            )
    lock_output(p, option)
    clean_stale(p)
    return p


def _stage_name(final: Path, tag: str, pid: int | None = None) -> Path:
    return final.with_name(f".{final.name}.pyroswarm-{tag}-{os.getpid() if pid is None else pid}")


def clean_stale(final: str | Path) -> list[Path]:
    """Remove the staging a killed writer of `final` left beside it (the caller holds the lock on
    `final`, so no live writer uses it). If the kill fell between the two renames of a swap (the old
    result moved aside, the new not yet in place), the old result goes back first. The paths removed."""
    final = Path(final)
    parent = final.parent if str(final.parent) else Path(".")
    pat = re.compile(rf"^\.{re.escape(final.name)}\.pyroswarm-({'|'.join(_STAGE_TAGS)})-\d+$")
    try:
        names = [n for n in os.listdir(parent) if pat.match(n)]
    except OSError:
        return []
    found = [parent / n for n in sorted(names)]
    olds = [f for f in found if ".pyroswarm-old-" in f.name]
    if olds and not os.path.lexists(final):
        olds[0].rename(final)
        found.remove(olds[0])
    for f in found:
        if f.is_dir() and not f.is_symlink():
            shutil.rmtree(f, ignore_errors=True)
        else:
            f.unlink(missing_ok=True)
    return found


@contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back for a few renames, so an interrupt never falls between them.

    On the main thread the Python handlers are swapped for one that only notes the signal, which is
    then handed to the old handler after the block: blocking the signal at the OS level would not do
    there, since the kernel gives a signal blocked on this thread to any other thread (BLAS, SCIP's
    watcher), and Python runs its handler all the same. Elsewhere the signals are blocked for this thread."""
    import threading

    sigs = [getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    if threading.current_thread() is threading.main_thread():
        noted: list[int] = []
        old = {s: signal.signal(s, lambda signum, frame: noted.append(signum)) for s in sigs}
        try:
            yield
        finally:
            for s, handler in old.items():
                signal.signal(s, handler)
            for s in dict.fromkeys(noted):
                handler = old[s]
                if callable(handler):
                    handler(s, None)
                elif handler == signal.SIG_DFL:
                    signal.raise_signal(s)
        return
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)


@contextmanager
def staged_files(*finals: Path) -> Iterator[list[Path]]:
    """Yield a hidden temporary path next to each of `finals`; when the block succeeds every one is
    renamed onto its final path, so the files appear together; on any error the temporary files go
    and the finals are left as they were."""
    finals = tuple(Path(f) for f in finals)
    tmps = [_stage_name(f, "tmp") for f in finals]
    try:
        yield tmps
        with _signals_held():
            for tmp, final in zip(tmps, finals, strict=True):
                tmp.replace(final)
    finally:
        for tmp in tmps:
            tmp.unlink(missing_ok=True)


def write_manifest(folder: Path, command: str | None = None) -> None:
    """Write `MANIFEST` into `folder`: every file it holds now, so a later run may replace it."""
    from pyroswarm import __version__

    data = {"kind": MANIFEST_KIND, "pyroswarm": __version__, "command": command, "files": _files_under(folder)}
    (folder / MANIFEST).write_text(json.dumps(data, indent=1) + "\n")


@contextmanager
def staged_output(
    final: str | Path, inputs: Iterable[str | Path | None] = (), command: str | None = None, keep_on_error: bool = False
) -> Iterator[Path]:
    """Yield a fresh hidden staging folder next to `final`; on success it gets its manifest and
    replaces `final` whole (module docstring). On any error the staging folder is removed (kept,
    with keep_on_error) and `final` is left as it was, so a failed run never leaves a half-written
    result behind. `final` is checked as `check_output_folder` checks it."""
    final = Path(final)
    took = str(_resolved(final)) not in _LOCKS  # a lock taken here is dropped here (library use)
    final = check_output_folder(final, "output", inputs=inputs)
    try:
        try:
            final.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{final}: cannot make its folder ({exc.strerror})") from None
        tmp = _stage_name(final, "staging")
        _STAGING.add(tmp)  # before it exists: an interrupt at any moment from here finds it in release_outputs
        try:
            if os.path.lexists(tmp):
                shutil.rmtree(tmp, ignore_errors=True)
            tmp.mkdir()  # not mkdtemp: its mode is 0700 whatever the umask
            yield tmp
            write_manifest(tmp, command)
        except BaseException:
            if not keep_on_error:
                shutil.rmtree(tmp, ignore_errors=True)
            _STAGING.discard(tmp)
            raise
        try:
            swap_in(tmp, final)  # a refusal here keeps the new result in tmp, and says so
        finally:
            _STAGING.discard(tmp)
    finally:
        if took:
            release_outputs(final)


def swap_in(tmp: Path, final: Path) -> None:
    """Replace `final` by the finished folder `tmp` with two renames, signals held back between
    them. `final` is checked again first: if someone put files of their own into it meanwhile, it
    is left alone and the new result stays in `tmp` (named in the error)."""
    if final.exists():
        extra = foreign_files(final) if final.is_dir() and not final.is_symlink() else [final.name]
        if extra:
            raise InputError(
                f"{final}: files were added to it during the run ({', '.join(extra[:_SHOWN])}); it is "
                f"left as it is, and the new result is in {tmp}"
            )
    old = _stage_name(final, "old")
    with _signals_held():
        if final.exists():
            final.rename(old)
        tmp.rename(final)
    if os.path.lexists(old):
        shutil.rmtree(old, ignore_errors=True)
