"""The ``"provenance"`` and ``"configuration"`` sections of every JSON record, keys unit-suffixed
(what they hold: docs/index.md, "Run folders, records and runners"), and :func:`to_jsonable`, the
walker that makes any record JSON values (non-finite floats null)."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import enum
import functools
import importlib.metadata
import math
import platform
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cobot_drill.resources import checkout_root, lock_file

#: The packages whose versions a record lists (distribution names; absent ones are null).
PACKAGES = (
    "cobot-drill", "mujoco", "pin", "numpy", "numba", "scipy", "control", "matplotlib", "rerun-sdk",
    "imageio", "imageio-ffmpeg",
)  # fmt: skip

_HEX40 = re.compile(r"^[0-9a-f]{40}$")


@functools.cache
def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def package_version() -> str:
    """The installed version of cobot-drill (``"unknown"`` if it is not installed)."""
    return _version("cobot-drill") or "unknown"


def package_versions() -> dict[str, str | None]:
    """``{distribution: version}`` of :data:`PACKAGES` (None: not installed; read once)."""
    return {name: _version(name) for name in PACKAGES}


def git_commit(root: Path | None = None) -> str | None:
    """The commit of the checkout ``root`` (default: the package's) from its ``.git``, or None."""
    root = checkout_root() if root is None else Path(root)
    if root is None:
        return None
    git = root / ".git"
    try:
        if git.is_file():  # a worktree: "gitdir: PATH"
            text = git.read_text().strip()
            if not text.startswith("gitdir:"):
                return None
            git = (root / text.split(":", 1)[1].strip()).resolve()
        head = (git / "HEAD").read_text().strip()
        if not head.startswith("ref:"):  # a detached HEAD
            return head if _HEX40.match(head) else None
        ref = head.removeprefix("ref:").strip()
        for base in (git, _common_dir(git)):
            p = base / ref
            if p.is_file():
                sha = p.read_text().strip()
                return sha if _HEX40.match(sha) else None
            packed = base / "packed-refs"
            if packed.is_file():
                for line in packed.read_text().splitlines():
                    parts = line.split()
                    if len(parts) == 2 and parts[1] == ref and _HEX40.match(parts[0]):
                        return parts[0]
    except OSError:
        return None
    return None


def _common_dir(git: Path) -> Path:
    """The shared ``.git`` of a worktree (its ``commondir`` file), else ``git`` itself."""
    p = git / "commondir"
    try:
        return (git / p.read_text().strip()).resolve() if p.is_file() else git
    except OSError:
        return git


def git_dirty(root: Path | None = None) -> bool | None:
    """Whether the checkout ``root`` had changes to tracked files when first asked (one ``git
    status`` per process); None without a checkout or git."""
    return _git_dirty(checkout_root() if root is None else Path(root))


@functools.cache
def _git_dirty(root: Path | None) -> bool | None:
    git = shutil.which("git")
    if root is None or git is None or not (root / ".git").exists():
        return None
    cmd = [git, "--no-optional-locks", "-C", str(root), "status", "--porcelain", "-uno"]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return bool(r.stdout.strip()) if r.returncode == 0 else None


def locked_versions(path: Path | None = None) -> dict[str, str]:
    """``{normalised distribution name: version}`` of the lock (``name==version`` lines)."""
    text = (lock_file() if path is None else Path(path)).read_text()
    out: dict[str, str] = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = (part.strip() for part in line.split("==", 1))
            out[_normalise(name)] = version
    return out


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def lock_comparison(path: Path | None = None) -> dict[str, Any]:
    """:data:`PACKAGES` installed against the lock: ``{"matches": bool, "differ": {name:
    {"locked": v, "installed": v}}}`` (not installed: no difference; unreadable lock: None)."""
    try:
        locked = locked_versions(path)
    except OSError:
        return {"matches": None, "differ": {}}
    installed = package_versions()
    differ = {
        name: {"locked": locked[_normalise(name)], "installed": version}
        for name, version in installed.items()
        if version is not None and locked.get(_normalise(name), version) != version
    }
    return {"matches": not differ, "differ": differ}


def lock_warning(comparison: Mapping[str, Any] | None = None) -> str | None:
    """One console line when the installed packages differ from the lock, else None."""
    comparison = lock_comparison() if comparison is None else comparison
    differ = comparison.get("differ") or {}
    if not differ:
        return None
    shown = ", ".join(f"{n} {d['installed']} (lock {d['locked']})" for n, d in differ.items())
    return (
        f"note: installed versions differ from the lock: {shown}; "
        "numbers may differ from the README's"
    )


def provenance(argv: list[str] | None = None) -> dict[str, Any]:
    """The ``"provenance"`` section of a record (module docstring)."""
    return {
        "cobot_drill_version": package_version(),
        "git_commit": git_commit(),
        "git_dirty": git_dirty(),
        "lock": lock_comparison(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": package_versions(),
        "command": list(sys.argv if argv is None else argv),
        "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


# --- units -------------------------------------------------------------------------------------
def unit_suffix(unit: str) -> str | None:
    """A unit's key suffix (``"N*s/m"`` -> ``"N_s_per_m"``, ``"Hz"`` -> ``"hz"``); ``""``: no unit;
    None: no single SI expression (``"s or m"``)."""
    unit = unit.strip()
    if not unit:
        return ""
    if not re.fullmatch(r"[A-Za-z0-9*/()^ ]+", unit) or " or " in unit:
        return None
    num, _, den = unit.partition("/")

    def tokens(text: str) -> list[str]:
        text = text.replace("(", " ").replace(")", " ").replace("*", " ").replace("^", "")
        return ["hz" if t == "Hz" else t for t in text.split()]

    top, bottom = tokens(num), tokens(den)
    if not top or (den and not bottom):
        return None
    return "_".join(top) + ("_per_" + "_".join(bottom) if bottom else "")


def si_key(name: str, unit: str) -> str:
    """``name`` with its unit appended unless it ends in it (``m_h``, kg -> ``m_h_kg``)."""
    suffix = unit_suffix(unit)
    if not suffix or name.endswith("_" + suffix) or name == suffix:
        return name
    return f"{name}_{suffix}"


def to_jsonable(x: Any) -> Any:
    """JSON values: dataclasses :func:`record_of`, enums, numpy, paths; non-finite floats None."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return record_of(x)
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, Mapping):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "tolist") and not isinstance(x, (str, bytes)):  # numpy arrays and scalars
        return to_jsonable(x.tolist())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def record_of(obj: Any) -> dict[str, Any]:
    """A configuration dataclass as a dict, keys unit-suffixed (:func:`si_key`; a unit that is no
    SI expression: a sibling ``NAME_unit``), values :func:`to_jsonable`."""
    if not (dataclasses.is_dataclass(obj) and not isinstance(obj, type)):
        raise TypeError(f"record_of needs a dataclass instance, got {type(obj).__name__}")
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        unit = str(f.metadata.get("unit", "") or "")
        value = to_jsonable(getattr(obj, f.name))
        suffix = unit_suffix(unit)
        if suffix is None:
            out[f.name] = value
            out[f"{f.name}_unit"] = unit
        else:
            out[si_key(f.name, unit)] = value
    return out


def configuration(**parts: Any) -> dict[str, Any]:
    """The ``"configuration"`` section: each part :func:`to_jsonable`."""
    return {name: to_jsonable(v) for name, v in parts.items()}


def with_provenance(
    doc: Mapping[str, Any], config: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """``doc`` with the ``"configuration"`` (``config``) and ``"provenance"`` sections."""
    out = dict(doc)
    out["configuration"] = configuration(**dict(config or {}))
    out["provenance"] = provenance()
    return out
