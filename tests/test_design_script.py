"""scripts/design_admittance.py end to end: bad input is one stderr line, exit status 2 and no
folder; a quick run writes strict JSON and the figure, and its recommendation meets set II's
margin at a lower cost."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "design_admittance.py"
QUICK = ["--model", "paper", "--n-rays", "9", "--n-masses", "9"]


def _main():
    spec = importlib.util.spec_from_file_location("design_admittance", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--margin", "IV"], "'IV' is not a parameter set; valid: I, II, III"),
        (["--margin", "-1"], "argument --margin: -1 is outside the allowed range"),
        (["--margin", "40"], "argument --margin: 40 is outside the allowed range"),
        (["--model", "robot"], "argument --model: 'robot' is not one of sim, paper"),
        (["--m-min", "100", "--m-max", "10"], "must be (low, high) with low < high"),
        (["--k-eq-min", "20000"], "k_eq_max = 17000.0 must be >= k_eq_min = 20000.0"),
        (["--rate", "300"], "admittance_rate_hz = 300 Hz must divide"),
        (["--n-rays", "2"], "argument --n-rays: 2 is outside the allowed range"),
        (["--delay", "x"], "argument --delay: 'x' is not an integer"),
        (["--config", "nope"], "not found"),
    ],
)
def test_bad_input_one_line_exit_2_no_folder(tmp_path, capsys, args, match) -> None:
    out = tmp_path / "out"
    assert _main()([*QUICK, "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0], err
    assert not out.exists()


def test_bad_input_subprocess(tmp_path) -> None:
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, str(SCRIPT), "--margin", "IV", "--out", str(out)],
                       capture_output=True, text=True, timeout=HANG_GUARD_S)  # fmt: skip
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and r.stdout == ""


def test_quick_run_writes_the_recommendation(tmp_path, capsys) -> None:
    out = tmp_path / "design"
    assert _main()([*QUICK, "--drive-margin", "0.5", "--out", str(out)]) == 0
    text = (out / "design.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    d = json.loads(text)
    assert {"recommendation", "sets", "versus_II", "map", "box", "switching", "seconds"} <= set(d)
    assert d["provenance"]["packages"]["mujoco"]
    ii = d["sets"]["II"]
    rec = d["recommendation"]["point"]
    # the worst case was searched over the box the file records: it lies at one of its vertices
    box, worst = d["box"], rec["worst"]["point"]
    for q, unit in (("m_eq", "kg"), ("b_eq", "N_s_per_m"), ("k_eq", "N_per_m")):
        assert worst[f"{q}_{unit}"] in (box[f"{q}_min_{unit}"], box[f"{q}_max_{unit}"]), q
    assert d["required_margin"] == {"given": "II", "db": ii["margin_db"]}
    assert rec["margin_db"] >= ii["margin_db"] - 0.011 and rec["cost"] < ii["cost"]
    assert d["versus_II"]["cost_change"] < 0
    assert rec["worst"]["location"] == "vertex" and rec["worst"]["corners_are_worst"] is True
    assert d["switching"]["accepted"] is True
    assert (out / "design.png").stat().st_size > 10_000
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].startswith("recommended m = ") and "wrote" in lines[-1]


def test_numeric_margin(tmp_path, capsys) -> None:
    out = tmp_path / "d6"
    assert _main()([*QUICK, "--margin", "6", "--out", str(out)]) == 0
    d = json.loads((out / "design.json").read_text())
    assert d["required_margin"]["db"] == 6.0
    assert d["recommendation"]["point"]["margin_db"] >= 5.99


@pytest.mark.slow
def test_default_run_robot_as_simulated(tmp_path) -> None:
    """The default: the robot as simulated at the controller's rate, set II's margin."""
    out = tmp_path / "sim"
    r = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out)], capture_output=True,
                       text=True, timeout=HANG_GUARD_S)  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = json.loads((out / "design.json").read_text())
    assert d["versus_II"]["cost_change"] < 0 and d["versus_II"]["margin_change_db"] > -0.011
