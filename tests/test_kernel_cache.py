"""The numba kernels where numba finds no writable place for its cache (no robot involved)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
#: The modules that define kernels (run.kernels.kernel), found in the source.
KERNEL_MODULES = tuple(
    sorted(
        str(f.relative_to(SRC / "cobot_drill").with_suffix(""))
        for f in (SRC / "cobot_drill").rglob("*.py")
        if "\n@kernel\n" in f.read_text()
    )
)


def test_the_kernels_compile_without_a_writable_cache(tmp_path):
    """The package's folders and the user's cache directory not writable (a read-only install,
    no home: here a file where numba's ``__pycache__`` and the cache directory would go): the
    kernel modules import and a kernel runs, compiled in the process (numba's cache=True raised
    RuntimeError 'no locator available' at the import)."""
    pkg = tmp_path / "src" / "cobot_drill"
    shutil.copytree(SRC / "cobot_drill", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    for m in KERNEL_MODULES:
        (pkg / m).parent.joinpath("__pycache__").write_text("not a folder")
    blocked = tmp_path / "cache_is_a_file"
    blocked.write_text("")
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(tmp_path / "src"), XDG_CACHE_HOME=str(blocked), HOME=str(blocked),
               PYTHONDONTWRITEBYTECODE="1")  # fmt: skip
    mods = ", ".join("cobot_drill." + m.replace("/", ".") for m in KERNEL_MODULES)
    code = f"import {mods}; print(cobot_drill.world.human.min_jerk(0.5, 1.0))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-600:]
    assert out.stdout.split() == ["(0.5,", "1.875)"]
