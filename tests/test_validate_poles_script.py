"""scripts/validate_poles.py: the pole table as JSON and figure, bad input refused before work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "validate_poles.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          cwd="/")  # fmt: skip


def test_one_mass_at_the_four_corners(tmp_path):
    out = tmp_path / "vp"
    r = _run("--masses", "20", "--no-soft", "--out", str(out))
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "poles.json").read_text())
    s = doc["summary"]
    assert doc["configuration"]["masses_kg"] == [20.0] and doc["provenance"]["command"]
    assert s["points"] == 12 and s["within_goal"] == 12
    assert s["max_abs_d_sigma_per_s"] <= 0.05 and s["max_abs_d_f_rel"] <= 0.02
    assert {p["verdict"] for p in doc["points"]} <= {"stable", "unstable", "undecided"}
    assert (out / "poles.png").stat().st_size > 20_000
    assert "12/12 points within" in r.stdout


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--masses", "-1"], "argument --masses: -1 is outside the allowed range"),
        (["--robot", "ur5"], "argument --robot"),
        (["--keq", "0"], "argument --keq: 0 is outside"),
        (["--axes", "x,w"], "argument --axes: direction 'w': name it by distinct base axes"),
        (["--axes", "x,x"], "argument --axes: 'x,x' names a direction twice"),
        (["--axes", "y", "--robot", "panda"], "has no drilling tool and scene"),
        (["--axes", "y", "--robot", "iiwa7", "--keq", "300"], "leaves no board beyond the hand"),
        (["--all-axes"], "--all-axes goes with --axes"),
    ],
)
def test_bad_input(tmp_path, args, match):
    out = tmp_path / "new"
    r = _run(*args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], r.stderr
    assert not out.exists()
