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
    assert main([*FAST, "--robot", "iiwa7", "--out", str(out)]) == 0
    doc = json.loads((out / "identification.json").read_text())
    assert set(doc) == {"6", "G", "configuration", "provenance"}
    assert doc["configuration"]["robot"] == "iiwa7" and doc["provenance"]["git_commit"]
    assert {"num", "den", "freqs_hz", "mag_db", "phase_deg", "fit_percent"} <= set(doc["6"])
    assert len(doc["6"]["num"]) == 2 and doc["6"]["den"][0] == 1.0
    assert {"k", "num", "den", "phase_margin_deg"} <= set(doc["G"])
    assert set(doc["G"]["k"]) == {"6"}
    assert (out / "bode_joints.png").stat().st_size > 0
    assert (out / "G_rootlocus_bode.png").stat().st_size > 0
    text = capsys.readouterr().out
    rows = text.splitlines()
    assert any(r.split()[:2] == ["6", "fit"] for r in rows), text  # the fitted T_6 ...
    assert any(r.split()[:1] == ["paper"] for r in rows), text  # ... beside the paper's


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--fmax", "600"], "argument --fmax: 600 is outside the allowed range [0.001, 500) Hz"),
        (["--fmin", "0"], "argument --fmin: 0 is outside"),
        (["--fmin", "1e-300"], "argument --fmin: 1e-300 is outside"),
        (["--fmin", "30"], "--fmin 30 Hz must be below --fmax 20 Hz"),
        (["--amplitude-deg", "0"], "argument --amplitude-deg: 0 is outside"),
        (["--amplitude-deg", "200"], "argument --amplitude-deg: 200 is outside"),
        (["--amplitude-deg", "80"], "leaves joint"),
        (["--workers", "100000"], "argument --workers: 100000 is outside"),
        (["--joints", "2,9"], "unknown joint(s) [9]"),
        (["--joints", "a"], "give joint numbers"),
        (["--pose", "0,1,2"], "give 7 comma-separated joint angles"),
        (["--dynamics", "/nonexistent.toml"], "not found"),
        (["--dynamics", "/tmp/dyn.txt"], "is a .toml file (the suffix may be left out)"),
        (
            ["--dynamics", "/tmp/no_such_dyn"],
            "/tmp/no_such_dyn.toml: joint-dynamics file not found",
        ),
    ],
)
def test_bad_input_exits_2_without_output(main, tmp_path, capsys, args, match):
    out = tmp_path / "run"
    assert main(["--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0], err
    assert err[0].startswith("identify.py: error: ")
    assert not out.exists()


def test_binary_dynamics_file_names_the_file(main, tmp_path, capsys):
    binary = tmp_path / "dyn.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    assert main(["--dynamics", str(binary), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dyn.toml: not a text file" in err[0]


def test_joints_all_is_every_joint():
    spec = importlib.util.spec_from_file_location("identify_script_all", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.parse_joints("all") == (1, 2, 3, 4, 5, 6, 7)


@pytest.mark.parametrize(
    ("robot", "joint", "origin", "against"),
    [
        ("iiwa7", "1", "stand-in assumption", "stand-in: the paper's T_2"),
        ("iiwa7", "6", "imposed: the paper's T_6", "paper"),
        ("iiwa7_physical", "3", "measured: the joint's physics", "stand-in: the paper's T_4"),
    ],
)
def test_each_joint_says_where_its_t_comes_from(main, tmp_path, capsys, robot, joint, origin,
                                                against):  # fmt: skip
    """Per joint: measured from the physics (iiwa7_physical) or imposed by the ideal arm's
    prefilter (the paper's T_i, or a stated stand-in), its bandwidth, and its deviation from the
    paper's T_i or the MIMO analysis's stand-in (joints 1, 3, 5, 7)."""
    argv = ["--robot", robot, "--joints", joint, "--fmin", "2", "--fmax", "20", "--nfreq", "4",
            "--multisine-below-hz", "0", "--workers", "1"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "run")]) == 0
    doc = json.loads((tmp_path / "run" / "identification.json").read_text())[joint]
    assert doc["origin"].startswith(origin) and doc["against"] == against
    assert 1.0 < doc["bandwidth_hz"] < 30.0 and doc["max_db"] >= 0.0 and doc["max_deg"] >= 0.0
    assert origin in capsys.readouterr().out
