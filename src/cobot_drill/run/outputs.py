"""Output folders that appear complete or not at all (:class:`RunDir`; guarantees and an example:
docs/index.md, "Run folders, records and runners")."""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import itertools
import json
import os
import secrets
import shutil
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from cobot_drill.errors import InputError, RunError
from cobot_drill.resources import runs_dir
from cobot_drill.run.interrupts import (
    check_interrupt,
    critical_section,
    handling_interrupt,
    interrupt_pending,
)
from cobot_drill.run.mujoco_log import (
    MUJOCO_LOG,
    MUJOCO_LOG_ENV,
    count_mujoco_warnings,
    restore_mujoco_log,
    route_as_parent,
    route_mujoco_log,
)
from cobot_drill.run.provenance import to_jsonable

_PARTIAL = ".partial"


class OutputError(InputError):
    """The requested output folder would overwrite earlier results, or cannot be created."""


class PublishError(RunError):
    """A complete run could not be published under its final name (it appeared meanwhile)."""


# --- files -----------------------------------------------------------------------------------
@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A hidden temporary sibling of ``path`` (same suffix), renamed to ``path`` at a clean exit of
    the block, else removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}-{secrets.token_hex(3)}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Strict JSON (:func:`to_jsonable`: non-finite floats null), written atomically."""
    text = json.dumps(to_jsonable(data), allow_nan=False, indent=1)
    with atomic_path(path) as tmp:
        tmp.write_text(text)


# --- MuJoCo's log: while a RunDir is open, into its folder -------------------------------------
# The run folders taking MuJoCo's log (the last one gets it) and the setting before the first.
_MJ_STACK: list[RunDir] = []
_MJ_BASE: list[tuple[str, bool, bool]] = []
_MJ_LOCK = threading.Lock()


def _mujoco_log_into(run: RunDir) -> tuple[str, bool, bool]:
    previous = route_mujoco_log(run.path / MUJOCO_LOG)
    os.environ[MUJOCO_LOG_ENV] = str((run.path / MUJOCO_LOG).absolute())
    return previous


def _mujoco_log_open(run: RunDir) -> None:
    with _MJ_LOCK:
        previous = _mujoco_log_into(run)
        if not _MJ_STACK:
            _MJ_BASE[:] = [previous]
        _MJ_STACK.append(run)


def _mujoco_log_close(run: RunDir) -> None:
    with _MJ_LOCK:  # idempotent: the watchdog's clean-up may race the main thread's
        if run in _MJ_STACK:
            _MJ_STACK.remove(run)
        if _MJ_STACK:
            _mujoco_log_into(_MJ_STACK[-1])
        else:
            if _MJ_BASE:
                restore_mujoco_log(_MJ_BASE.pop())
            os.environ.pop(MUJOCO_LOG_ENV, None)


route_as_parent()


# --- folders ---------------------------------------------------------------------------------
def _names(base: Path, stem: str) -> Iterator[Path]:
    """``base/stem``, then ``base/stem_1``, ``base/stem_2`` ..."""
    yield base / stem
    for n in range(1, 10000):
        yield base / f"{stem}_{n}"


def _stem(prefix: str) -> str:
    return f"{prefix}_{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"


def new_run_dir(prefix: str, out: str | Path | None = None) -> Path:
    """A library function's output folder, not created: ``out`` (:func:`check_output_folder`) or
    a new ``runs_dir()/prefix_YYYYmmdd-HHMMSS[_n]``."""
    if out is not None:
        return check_output_folder(out)
    return next(p for p in _names(runs_dir(), _stem(prefix)) if not p.exists())


def partial_name(final: Path) -> Path:
    """The claim and workspace of the folder ``final``: its hidden sibling ``.NAME.partial``."""
    return final.parent / f".{final.name}{_PARTIAL}"


def rename_noreplace(src: Path, dst: Path) -> None:
    """Rename the folder ``src`` to ``dst``: FileExistsError if it exists, OSError if written into
    meanwhile (no platform call: why in docs/index.md)."""
    os.mkdir(dst)
    try:
        os.rename(src, dst)
    except BaseException:
        with contextlib.suppress(OSError):
            os.rmdir(dst)
        raise


def _remove_empty(dirs: list[Path]) -> None:
    for d in reversed(dirs):
        with contextlib.suppress(OSError):
            d.rmdir()


_Claim = tuple[Path, Path, list[Path], tuple[str, Path] | None]


def _claim_auto(prefix: str, root: str | Path | None) -> _Claim:
    """(final, partial, [], (stem, base)) of the first free ``base/prefix_DATE-TIME[_n]``."""
    base = runs_dir() if root is None else Path(root)
    try:  # the root is shared by all runs: created if missing, never removed
        base.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output root {base}: {exc.strerror}") from None
    stem = _stem(prefix)
    for final in _names(base, stem):
        if os.path.lexists(final):
            continue
        partial = partial_name(final)
        try:
            os.mkdir(partial)
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"cannot create a folder in {base}: {exc.strerror}") from None
        if os.path.lexists(final):  # published between our two looks: not ours
            os.rmdir(partial)
            continue
        return final, partial, [], (stem, base)
    raise OutputError(f"no free folder name {stem}_N in {base}")  # pragma: no cover


def _claim_explicit(out: str | Path) -> _Claim:
    """(final, partial, the parent folders created, None) of ``--out``."""
    final = check_output_folder(out)
    created: list[Path] = []
    partial = partial_name(final)
    try:
        for d in reversed(list(itertools.takewhile(lambda p: not p.exists(), final.parents))):
            with contextlib.suppress(FileExistsError):
                d.mkdir()
                created.append(d)
        os.mkdir(partial)
    except OSError as exc:
        _remove_empty(created)
        if isinstance(exc, FileExistsError):
            raise OutputError(
                f"--out {final} is being written by another run ({partial.name} exists; if no "
                "run is using it, a killed run left it: remove it)"
            ) from None
        raise OutputError(f"--out {final}: cannot create it: {exc.strerror}") from None
    return final, partial, created, None


#: This process's open run folders (for :mod:`.exits`' emergency clean-up) and the final names of
#: those it removed unpublished or published (for an interrupted run's one line).
_LIVE: set[RunDir] = set()
_LIVE_LOCK = threading.Lock()
_DISCARDED: list[Path] = []
_PUBLISHED: list[Path] = []


def live_run_dirs() -> list[RunDir]:
    """The run folders of this process that are claimed and not yet published or removed."""
    with _LIVE_LOCK:
        return list(_LIVE)


def take_discarded() -> tuple[list[Path], list[Path]]:
    """The final names of the folders removed unpublished and of those published, since last."""
    with _LIVE_LOCK:
        out = (list(_DISCARDED), list(_PUBLISHED))
        _DISCARDED.clear()
        _PUBLISHED.clear()
    return out


class RunDir:
    """A run's output folder (:meth:`create`, a context manager: left unpublished, it removes the
    partial folder and the parents it created), to write in :attr:`path`."""

    def __init__(
        self, final: Path, partial: Path, created: list[Path], auto: tuple[str, Path] | None
    ) -> None:
        self.final = final
        self.path = partial
        self.published = False
        self.mujoco_warnings = 0  # counted at publish
        self._created = created
        self._auto = auto  # (stem, base) of an automatic name; None: --out
        self._mj_log = False
        with _LIVE_LOCK:
            _LIVE.add(self)

    @classmethod
    def create(
        cls, prefix: str, out: str | Path | None = None, root: str | Path | None = None
    ) -> RunDir:
        """Claim ``out`` (new, or an existing empty folder) or a new
        ``root/prefix_YYYYmmdd-HHMMSS[_n]`` (``root`` default :func:`runs_dir`); OutputError saying
        why."""
        check_interrupt()
        run = None
        try:
            with critical_section():  # a signal now is raised once the claim is recorded
                if out is None:
                    run = cls(*_claim_auto(prefix, root))
                else:
                    run = cls(*_claim_explicit(out))
                    check_output_folder(run.final)  # it may have been filled between two looks
                _mujoco_log_open(run)
                run._mj_log = True
        except BaseException:
            if run is not None:
                run.discard()
            raise
        return run

    # --- writing -----------------------------------------------------------------------
    def _target(self, name: str | Path) -> Path:
        rel = Path(name)
        if rel.is_absolute() or ".." in rel.parts or not rel.parts:
            raise OutputError(f"{name!s}: a file of a run folder must be a relative path inside it")
        return self.path / rel

    @contextlib.contextmanager
    def path_for(self, name: str | Path) -> Iterator[Path]:
        """:func:`atomic_path` of the file ``name``: ``with run.path_for("a.png") as p: ...``."""
        with atomic_path(self._target(name)) as tmp:
            yield tmp

    def file(self, name: str | Path) -> Path:
        """Where the file ``name`` will be, for library functions that write it themselves."""
        target = self._target(name)
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write_text(self, name: str | Path, text: str) -> Path:
        """Write ``text`` (UTF-8) to the file ``name`` atomically; returns its path."""
        with self.path_for(name) as tmp:
            tmp.write_bytes(text.encode())
        return self._target(name)

    def write_json(self, name: str | Path, data: dict[str, Any]) -> Path:
        """Strict JSON (:func:`write_json`) to the file ``name`` atomically; returns its path."""
        target = self._target(name)
        write_json(target, data)
        return target

    # --- ending ------------------------------------------------------------------------
    def _stop_mujoco_log(self) -> None:
        if self._mj_log:
            self._mj_log = False
            _mujoco_log_close(self)

    def publish(self) -> Path:
        """Rename the complete folder to :attr:`final` (now :attr:`path`); Interrupted: nothing
        published; PublishError: ``--out`` appeared meanwhile (an automatic name takes the next)."""
        if self.published:
            return self.final
        check_interrupt()
        self._stop_mujoco_log()
        self.mujoco_warnings = count_mujoco_warnings(self.path / MUJOCO_LOG)
        with critical_section():
            final = self._rename_to_final()
            self.final = self.path = final
            self.published = True
            with _LIVE_LOCK:
                _LIVE.discard(self)
                _PUBLISHED.append(final)
        return self.final

    def _rename_to_final(self) -> Path:
        if self._auto is None:
            try:
                if self.final.is_dir():  # the empty folder the user gave: replaced in one step
                    os.rename(self.path, self.final)
                else:
                    rename_noreplace(self.path, self.final)
            except OSError as exc:
                if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR):
                    raise
                raise PublishError(
                    f"--out {self.final} appeared or was written to by someone else during the "
                    "run; nothing published"
                ) from None
            return self.final
        stem, base = self._auto
        for final in itertools.chain([self.final], itertools.islice(_names(base, stem), 1, None)):
            claimed_by_other = final != self.final and os.path.lexists(partial_name(final))
            if os.path.lexists(final) or claimed_by_other:
                continue
            try:
                rename_noreplace(self.path, final)
            except FileExistsError:
                continue
            return final
        raise PublishError(f"no free folder name {stem}_N in {base}")  # pragma: no cover

    def discard(self) -> None:
        """Remove the partial folder (renamed aside first: the claim ends) and its new parents."""
        if self.published:
            return
        if interrupt_pending() is not None:
            handling_interrupt.set()
        self._stop_mujoco_log()
        with critical_section():
            with _LIVE_LOCK:
                if self not in _LIVE:
                    return
                _LIVE.discard(self)
                _DISCARDED.append(self.final)
            doomed = self.path.with_name(f"{self.path.name}.removing-{secrets.token_hex(3)}")
            try:
                os.rename(self.path, doomed)
            except OSError:
                doomed = self.path
            shutil.rmtree(doomed, ignore_errors=True)
            _remove_empty(self._created)

    def __enter__(self) -> RunDir:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self.published:
            self.discard()

    def __repr__(self) -> str:
        state = "published" if self.published else "partial"
        return f"RunDir({str(self.final)!r}, {state})"


def check_output_folder(out: str | Path) -> Path:
    """``out`` if it can be a run's folder (new or empty, creatable: probed); else OutputError."""
    p = Path(out)
    if str(out) == "":
        raise OutputError("--out is empty; give a folder")
    probe_in = p.parent
    if p.exists() or p.is_symlink():
        if not p.is_dir():
            raise OutputError(f"--out {p} is a file, not a folder; choose a new folder")
        try:
            empty = not any(p.iterdir())
        except OSError as exc:
            raise OutputError(f"--out {p} cannot be read: {exc.strerror}") from None
        if not empty:
            raise OutputError(f"--out {p} already exists and is not empty; choose a new folder")
    else:
        while not probe_in.exists():
            if probe_in.is_symlink():
                raise OutputError(f"--out {p}: {probe_in} is a broken link")
            probe_in = probe_in.parent
    if not probe_in.is_dir():
        raise OutputError(f"--out {p}: cannot create it, {probe_in} is a file")
    try:
        probe = probe_in / f".cobot_drill-probe-{os.getpid()}-{secrets.token_hex(3)}"
        os.mkdir(probe)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputError(
            f"--out {p}: cannot create a folder in {probe_in}: {exc.strerror}"
        ) from None
    return p
