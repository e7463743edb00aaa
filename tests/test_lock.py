"""The lock (requirements/lock.txt): what the README's numbers were made with, the ranges that say
what is tested, and the records that compare the installed versions with it."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

from cobot_drill.resources import lock_file
from cobot_drill.run.provenance import (
    PACKAGES,
    lock_comparison,
    lock_warning,
    locked_versions,
    provenance,
)

ROOT = Path(__file__).resolve().parents[1]
#: The packages whose numerics the bit-for-bit tests pin (issue 22).
PINNED_NUMERICS = ("mujoco", "pin", "numpy", "numba", "scipy", "control")


def _dependencies() -> dict[str, Requirement]:
    doc = tomllib.loads((ROOT / "pyproject.toml").read_text())
    reqs = (Requirement(r) for r in doc["project"]["dependencies"])
    return {r.name: r for r in reqs}


def test_the_checkouts_lock_is_the_packages():
    assert (ROOT / "requirements" / "lock.txt").resolve() == lock_file().resolve()


def test_the_ranges_admit_the_lock_and_stop_at_the_next_minor():
    locked, deps = locked_versions(), _dependencies()
    for name in PINNED_NUMERICS:
        v = Version(locked[name])
        spec = deps[name].specifier
        assert spec.contains(v), (name, str(spec), str(v))
        next_minor = Version(f"{v.major}.{v.minor + 1}")
        assert not spec.contains(next_minor), (name, str(spec))
        assert not spec.contains(Version(f"{v.major + 1}.0")), (name, str(spec))


def test_every_direct_dependency_is_locked():
    locked = locked_versions()
    for name in _dependencies():
        assert re.sub(r"[-_.]+", "-", name).lower() in locked, name


def test_both_readme_commands_install_the_lock():
    text = (ROOT / "README.md").read_text()
    lines = [ln for ln in text.splitlines() if "pip install" in ln and "venv .venv" in ln]
    assert len(lines) == 2
    assert all("-c requirements/lock.txt" in ln for ln in lines)


def test_a_difference_from_the_lock_is_named(tmp_path):
    lock = tmp_path / "lock.txt"
    lock.write_text("# a comment\nnumpy==0.0.1\nnot-installed-pkg==1.0\n")
    cmp = lock_comparison(lock)
    assert cmp["matches"] is False
    assert set(cmp["differ"]) == {"numpy"} and cmp["differ"]["numpy"]["locked"] == "0.0.1"
    line = lock_warning(cmp)
    assert line is not None and "numpy" in line and "(lock 0.0.1)" in line
    assert "numbers may differ from the README's" in line
    assert lock_warning({"matches": True, "differ": {}}) is None


def test_records_carry_the_comparison_and_the_checkouts_state():
    p = provenance(["x"])
    assert p["lock"]["matches"] in (True, False)
    assert set(p["lock"]["differ"]) <= set(PACKAGES)
    assert p["git_dirty"] in (True, False, None)
