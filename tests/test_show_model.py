"""scripts/show_model.py prints the newcomer's summary; bad input exits 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "show_model.py"


def test_show_model_prints_an_elastic_arms_stiffness():
    r = subprocess.run([sys.executable, str(SCRIPT), "--robot", "iiwa7_physical"],
                       capture_output=True, text=True, cwd="/")  # fmt: skip
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("JPC TCP stiffness"))
    assert "small-signal model" in line and "static: held" in line


def test_show_model_prints_summary():
    r = subprocess.run([sys.executable, str(SCRIPT), "--robot", "iiwa7"], capture_output=True,
                       text=True, cwd="/")  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for needle in (
        "arm joints",
        "j2: [-2.09440, +2.09440]",
        "ft_int_force",
        "paper_ref",
        "k2 = -0.1896",
        "k4 = +1.6550",
        "k6 = -0.4654",
        "TCP (tcp) at theta_nom",
        "joints moving the TCP along the axis (|k_i| > 1e-3): [2, 4, 6]",
    ):
        assert needle in out
    line = next(x for x in out.splitlines() if x.startswith("JPC TCP stiffness"))
    k = float(line.split(": ")[1].split(" N/m")[0])
    assert k >= 1e5  # the stiffness requirement, measured


def test_show_model_panda():
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--robot", "panda"], capture_output=True, text=True, cwd="/"
    )
    assert r.returncode == 0, r.stderr
    assert "robot: panda" in r.stdout and "panda_joint7" in r.stdout
    assert "(|k_i| > 1e-3): [2, 3, 4, 6]" in r.stdout


def test_show_model_unknown_robot_lists_valid_ones():
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--robot", "ur5"], capture_output=True, text=True, cwd="/"
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith(
        "show_model.py: error: argument --robot: unknown robot 'ur5'; valid robots: iiwa7"
    )
    assert "panda" in lines[0]


def test_show_model_empty_robot_name():
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--robot", ""], capture_output=True, text=True, cwd="/"
    )
    assert r.returncode == 2 and "argument --robot: is empty" in r.stderr
