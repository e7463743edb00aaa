"""scripts/run_drill.py: the main job's command line, its outputs and its bad-input paths."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "run_drill.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        capture_output=True,
        text=True,
        cwd="/",
        timeout=HANG_GUARD_S,
    )


def test_one_trial_of_set_II_writes_summary(tmp_path):
    out = tmp_path / "run"
    r = _run("--set", "II", "--reps", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert (
        "prediction for m = 20 kg, b = 900 N·s/m at the scenario's k_eq = k_e + k_h = 16599 + 401 "
        "= 17000 N/m" in r.stdout
    )
    assert "prediction vs trials: consistent" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert (s["set"], s["m_kg"], s["b_N_s_per_m"]) == ("II", 20.0, 900.0)
    keys = {
        "rep",
        "completed",
        "safety_stop",
        "depth_m",
        "depth_error_m",
        "A_V_m_per_s",
        "E_h_drive_J",
        "E_h_pen_J",
        "mean_F_h_drive_N",
        "mean_v_drive_m_per_s",
        "peak_F_int_N",
        "duration_s",
    }
    assert keys <= set(s["trials"][0])
    verdicts = s["prediction"]["verdicts"]
    assert len(verdicts) == 3 and all(v["robust_over_operator_bounds"] for v in verdicts)
    # the prediction is of the scenario the trials ran: this operator on this board
    scen, op, board = (
        s["prediction"]["scenario"],
        s["configuration"]["operator"],
        s["configuration"]["material"],
    )
    assert scen["k_eq_N_per_m"] == pytest.approx(op["k_h_N_per_m"] + board["k_e_N_per_m"])
    assert scen["b_eq_N_s_per_m"] == pytest.approx(op["b_h_N_s_per_m"] + board["b_e_N_s_per_m"])
    assert scen["m_eq_kg"] == pytest.approx(op["m_h_kg"])
    assert s["provenance"]["git_commit"] and s["provenance"]["lock"]["matches"] in (True, False)
    z = np.load(out / "trial_00.npz")
    assert z["F_int"].size == z["t"].size > 1000
    assert (out / "signals.png").stat().st_size > 10_000
    # Never overwrite: the same --out again is refused.
    r2 = _run("--set", "II", "--reps", "1", "--out", str(out))
    assert r2.returncode == 2 and "already exists" in r2.stderr


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--set", "IV"], "unknown parameter set 'IV'"),
        (
            ["--m", "0", "--b", "900"],
            "argument --m: 0 is outside the allowed range [0.01, 1000] kg",
        ),
        (["--m", "20", "--b", "nan"], "argument --b: nan is outside the allowed range"),
        (["--m", "20", "--b", "1e-300"], "argument --b: 1e-300 is outside"),
        (["--m", "1e300", "--b", "900"], "argument --m: 1e300 is outside"),
        (["--set", "II", "--reps", "0"], "argument --reps: 0 is outside the allowed range"),
        (["--set", "II", "--seed", "-1"], "argument --seed: -1 is outside the allowed range"),
        (["--set", "II", "--keq", "1e300"], "argument --keq: 1e300 is outside"),
        (["--set", "II", "--m", "3"], "either --set or --m/--b"),
        (["--set", "II", "--material", "oak"], "unknown material 'oak'"),
        (["--set", "II", "--material", ""], "argument --material: is empty"),
        (["--set", "II", "--human", ""], "argument --human: is empty"),
        (["--reps", "abc"], "argument --reps: 'abc' is not an integer"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_no_folder(tmp_path, args, match):
    out = tmp_path / "never"
    r = _run(*args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], r.stderr
    assert not out.exists()


def test_unusable_out_is_refused_before_any_work(tmp_path):
    """A file, a path below a file, or a place where no folder can be made: one line, exit 2."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    for out, match in (
        (afile, "is a file, not a folder"),
        (afile / "sub", "is a file"),
        (Path("/proc/x"), "cannot create a folder in /proc"),
    ):
        r = _run("--set", "II", "--reps", "1", "--no-rerun", "--out", str(out))
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("run_drill.py: error: argument --out:")
        assert match in lines[0]


def test_binary_or_empty_scenario_file_names_the_file(tmp_path):
    binary = tmp_path / "human_bin.toml"
    binary.write_bytes(bytes(range(256)))
    empty = tmp_path / "trial_empty.toml"
    empty.write_text("# nothing\n")
    for args, match in (
        (["--human", str(binary)], "human_bin.toml: not a text file"),
        (["--trial", str(empty)], "trial_empty.toml: the trial scenario is empty"),
    ):
        r = _run("--set", "II", *args, "--out", str(tmp_path / "never"))
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and match in lines[0], r.stderr
    assert not (tmp_path / "never").exists()


def test_bad_scenario_file_names_file_and_key(tmp_path):
    bad = tmp_path / "human_bad.toml"
    bad.write_text("[human]\nm_h = 2.0\nreaction_delay = 0.2\n")
    r = _run("--set", "II", "--human", str(bad), "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    assert "human_bad.toml: [human]: unknown key 'reaction_delay'" in r.stderr
    deep = tmp_path / "human_deep.toml"
    deep.write_text("[human]\ntarget_depth_m = 0.012\n")
    r = _run("--set", "II", "--human", str(deep), "--out", str(tmp_path / "y"))
    assert r.returncode == 2 and "not less than the board thickness" in r.stderr


def test_failure_during_the_trials_leaves_no_partial_folder(tmp_path):
    """A run that fails after it started (here: the stage cannot reach the second hole in the
    allowed time) exits 2 with one line and removes the folder it had begun to fill."""
    src = (ROOT / "scenarios" / "trial.toml").read_text()
    bad = tmp_path / "trial_slow_stage.toml"
    bad.write_text(src.replace("stage_move_max_s = 3.0", "stage_move_max_s = 0.1"))
    out = tmp_path / "run"
    r = _run("--set", "II", "--reps", "2", "--trial", str(bad), "--out", str(out))
    assert r.returncode == 2
    assert "the stage did not reach hole 1" in r.stderr and r.stderr.count("\n") == 1
    assert not out.exists()


def test_a_schedule_runs_checked_and_recorded(tmp_path):
    """--schedule: the variable admittance of a TOML file, its switching checked on the robot as
    simulated before the trials, the prediction for its mode in contact, the switch logged."""
    out = tmp_path / "sched"
    r = _run("--schedule", "transparent_robust", "--reps", "1", "--no-rerun", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "schedule (phase rule): transparent (1 kg, 519 N·s/m), robust (1 kg, 727 N·s/m)" in (
        r.stdout)  # fmt: skip
    assert "prediction for m = 1 kg, b = 727 N·s/m" in r.stdout  # the mode in contact
    s = json.loads((out / "summary.json").read_text())
    assert [md["name"] for md in s["configuration"]["schedule"]["modes"]] == [
        "transparent",
        "robust",
    ]
    z = np.load(out / "trial_00.npz")
    assert set(np.unique(z["admittance_mode"])) == {0.0, 1.0}  # driving light, contact robust
    bad = _run("--schedule", "transparent_robust", "--set", "II", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "without --set/--m/--b" in bad.stderr
    assert not (tmp_path / "x").exists()
