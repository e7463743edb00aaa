"""Where the project's data lives: ``models/``, ``scenarios/`` and the output root ``runs/``.

The package is installed in editable mode from a checkout (``pip install -e .``), so these folders
are found relative to this file, from any working directory. ``COBOT_DRILL_ROOT`` overrides the
checkout root.
"""

from __future__ import annotations

import os
from pathlib import Path

from cobot_drill.errors import ModelError


def project_root() -> Path:
    """The checkout root holding ``models/`` and ``scenarios/``.

    Raises:
        ModelError: if no such folder is found.
    """
    env = os.environ.get("COBOT_DRILL_ROOT")
    root = Path(env) if env else Path(__file__).resolve().parents[2]
    if not (root / "models").is_dir():
        raise ModelError(
            f"cannot find the models/ folder under {root}; install the package from a checkout "
            "with `pip install -e .` or set COBOT_DRILL_ROOT to the checkout"
        )
    return root


def models_dir() -> Path:
    """The ``models/`` folder (MJCF files)."""
    return project_root() / "models"


def scenarios_dir() -> Path:
    """The ``scenarios/`` folder (TOML scenario files)."""
    return project_root() / "scenarios"


def runs_dir() -> Path:
    """The default parent folder of run outputs (git-ignored)."""
    return project_root() / "runs"
