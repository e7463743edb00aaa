"""MuJoCo's log (by default ``MUJOCO_LOG.TXT`` in the working directory) to a file of ours or off;
a setting made before MuJoCo is imported is applied when it is (options never load MuJoCo)."""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.util
import os
import sys
from pathlib import Path
from typing import Any

from cobot_drill.errors import InputError

#: File name of MuJoCo's log (MuJoCo's own default name).
MUJOCO_LOG = "MUJOCO_LOG.TXT"
#: Environment variable naming the open run folder's log, for the worker processes.
MUJOCO_LOG_ENV = "COBOT_DRILL_MUJOCO_LOG"

#: (logfile, logto_file, logto_console): MuJoCo's defaults, and the setting waiting for its import.
_DEFAULT = (MUJOCO_LOG, True, True)
_pending: list[tuple[str, bool, bool]] = []


def _set(mujoco: Any, setting: tuple[str, bool, bool]) -> None:
    cfg = mujoco.MjLogConfig.get()
    cfg.logfile, cfg.logto_file, cfg.logto_console = setting
    cfg.set()


def _get(mujoco: Any) -> tuple[str, bool, bool]:
    cfg = mujoco.MjLogConfig.get()
    return str(cfg.logfile), bool(cfg.logto_file), bool(cfg.logto_console)


class _ApplyOnImport(importlib.abc.MetaPathFinder):
    """Finds ``mujoco`` as the other finders do and applies the pending setting once loaded."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name != "mujoco":
            return None
        with contextlib.suppress(ValueError):
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        load = spec.loader.exec_module

        def exec_module(module: Any) -> None:
            load(module)
            if _pending:
                _set(module, _pending.pop())

        spec.loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


def _loaded() -> Any:
    mujoco = sys.modules.get("mujoco")
    return mujoco if mujoco is not None and hasattr(mujoco, "MjLogConfig") else None


def _configure(setting: tuple[str, bool, bool]) -> tuple[str, bool, bool]:
    if (mujoco := _loaded()) is not None:
        old = _get(mujoco)
        _set(mujoco, setting)
        return old
    old = _pending.pop() if _pending else _DEFAULT
    _pending.append(setting)
    if not any(isinstance(f, _ApplyOnImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _ApplyOnImport())
    return old


def route_mujoco_log(path: str | Path | None, console: bool = False) -> tuple[str, bool, bool]:
    """MuJoCo's log to the file ``path`` (None: no file; ``console``: printed too) in this process;
    returns the previous setting."""
    if path is None:
        mujoco = _loaded()
        logfile = _get(mujoco)[0] if mujoco is not None else (_pending or [_DEFAULT])[-1][0]
        return _configure((logfile, False, console))
    text = str(Path(path).absolute())
    if len(text.encode()) >= 1023:
        raise InputError(f"MuJoCo log path {text!r} is longer than MuJoCo takes (1023 bytes)")
    return _configure((text, True, console))


#: Undo :func:`route_mujoco_log` (given the setting it returned).
restore_mujoco_log = _configure


def count_mujoco_warnings(path: Path) -> int:
    """Number of messages in a MuJoCo log file (0 if there is none)."""
    try:
        text = path.read_text(errors="replace")
    except FileNotFoundError:
        return 0
    return sum(1 for line in text.splitlines() if line.startswith(("WARNING", "ERROR")))


def route_as_parent() -> None:
    """In a worker process of a run (:data:`MUJOCO_LOG_ENV` inherited): log where the run does."""
    path = os.environ.get(MUJOCO_LOG_ENV)
    if path:
        with contextlib.suppress(Exception):
            route_mujoco_log(path)
