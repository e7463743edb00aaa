"""scripts/identify.py: output folder contents, and bad input → one stderr line, exit 2."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "identify.py"
FAST = ["--joints", "6", "--fmin", "1", "--fmax", "20", "--nfreq", "5"]
FAST += ["--multisine-below-hz", "0", "--workers", "1"]


@pytest.fixture(scope="module")
def main():
    spec = importlib.util.spec_from_file_location("identify_script", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


def test_writes_json_and_figures(main, tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*FAST, "--out", str(out)]) == 0
    doc = json.loads((out / "identification.json").read_text())
    assert set(doc) == {"6", "G"}
    assert {"num", "den", "freqs_hz", "mag_db", "phase_deg", "fit_percent"} <= set(doc["6"])
    assert len(doc["6"]["num"]) == 2 and doc["6"]["den"][0] == 1.0
    assert set(doc["G"]) == {"k", "num", "den", "phase_margin_deg"}
    assert set(doc["G"]["k"]) == {"6"}
    assert (out / "bode_joints.png").stat().st_size > 0
    assert (out / "G_rootlocus_bode.png").stat().st_size > 0
    text = capsys.readouterr().out
    assert "paper" in text and "joint 6:" in text


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--fmax", "600"], "fmax = 600.0 Hz is outside (0, 500) Hz"),
        (["--fmin", "0"], "fmin = 0.0 Hz is outside"),
        (["--amplitude-deg", "0"], "positive number of degrees"),
        (["--amplitude-deg", "200"], "leaves joint"),
        (["--joints", "2,9"], "unknown joint(s) [9]"),
        (["--joints", "a"], "give joint numbers"),
        (["--config", "0,1,2"], "7 joint angles"),
        (["--dynamics", "/nonexistent.toml"], "not found"),
    ],
)
def test_bad_input_exits_2_without_output(main, tmp_path, capsys, args, match):
    out = tmp_path / "run"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]
    assert not out.exists()
