"""Where the project's data lives: package data ``models/`` and ``scenarios/``
(importlib.resources) and the output root ``runs/`` (``COBOT_DRILL_RUNS`` overrides it)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from cobot_drill.errors import ModelError


def data_dir() -> Path:
    """The package's data folder (``models/``, ``scenarios/``); ModelError if it is missing."""
    root = Path(str(resources.files("cobot_drill") / "data"))
    if not (root / "models").is_dir() or not (root / "scenarios").is_dir():
        raise ModelError(
            f"the package data is missing under {root} (models/, scenarios/): reinstall cobot-drill"
        )
    return root


def models_dir() -> Path:
    """The ``models/`` folder (MJCF files)."""
    return data_dir() / "models"


def scenarios_dir() -> Path:
    """The ``scenarios/`` folder (TOML scenario files)."""
    return data_dir() / "scenarios"


def lock_file() -> Path:
    """The lock of the exact package versions the README's numbers were made with."""
    return Path(str(resources.files("cobot_drill") / "data" / "lock.txt"))


def checkout_root() -> Path | None:
    """The source checkout the package runs from (editable install), or None if installed."""
    here = Path(__file__).resolve()
    root = here.parents[2]
    if (root / "pyproject.toml").is_file() and here.parent.parent.name == "src":
        return root
    return None


def runs_dir() -> Path:
    """The default parent folder of run outputs (git-ignored in a checkout)."""
    env = os.environ.get("COBOT_DRILL_RUNS")
    if env:
        return Path(env)
    root = checkout_root()
    return (root if root is not None else Path.cwd()) / "runs"
