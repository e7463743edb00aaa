"""scripts/reproduce_paper.py --quick: the report's table rows, not just that files exist."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import HANG_GUARD_S

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "reproduce_paper.py"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "report"
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd="/",
        timeout=HANG_GUARD_S,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    return out, r.stdout


def test_progress_lines_per_stage(report):
    _, stdout = report
    for stage in ("[1] identification", "[2] stability", "[3] drilling trials", "[4] beyond",
                  "[5] beyond the paper: design", "[6] beyond the paper: arm physics"):  # fmt: skip
        assert stage in stdout


def test_report_rows_carry_the_papers_numbers(report):
    out, _ = report
    rows = {r["quantity"]: r for r in json.loads((out / "report.json").read_text())["rows"]}
    expect_pass = [
        "k2 (eq. G = Σ k_i T_i)",
        "k4 (eq. G = Σ k_i T_i)",
        "k6 (eq. G = Σ k_i T_i)",
        "T2(jω) 0.01–20 Hz, fit vs paper",
        "T4(jω) 0.01–20 Hz, fit vs paper",
        "T6(jω) 0.01–20 Hz, fit vs paper",
        "phase margin of identified G",
        "phase margin of the paper's G",
        "m=50, b=780, k_eq=17000: stable with m_eq=5, unstable with m_eq=0",
        "k_eq=401, m=0.5: lowest allowable b with b_eq=41",
        "k_eq=401, m=0.5, b=17: stable with b_eq=0, unstable with b_eq=41",
    ]
    for q in expect_pass:
        assert rows[q]["passed"] is True, rows[q]
    assert rows["phase margin of the paper's G"]["paper"] == "136°"
    pm = float(rows["phase margin of identified G"]["ours"].rstrip("°"))
    assert abs(pm - 136.0) <= 2.0
    for name in ("I", "II", "III"):
        assert any(q.startswith(f"set {name} (") for q in rows)
    assert sum(q.startswith("finding:") for q in rows) >= 6
    assert all(r["passed"] in (True, False, None) for r in rows.values())
    # Beyond the paper: the worked examples, like for like: in the paper-ideal scenario against
    # the paper, on the default robot against the analysis of the robot as simulated.
    for kind in ("paper-ideal scenario", "robot as simulated"):
        ex = [q for q in rows if q.startswith(f"worked example, {kind}:")]
        assert len(ex) == 4 and all(rows[q]["passed"] is True for q in ex), ex
    ideal = [q for q in rows if q.startswith("paper-ideal boundary, m=")]
    assert len(ideal) == 4 and all(rows[q]["passed"] is True for q in ideal)
    for q in ("simulated boundary vs the analysis", "pole for pole"):
        (key,) = [k for k in rows if k.startswith(q)]
        assert rows[key]["passed"] is True, rows[key]
    assert sum(q.startswith("finding robustness:") for q in rows) == 5
    assert rows["fault scenarios: no NaN, no crash"]["passed"] is True
    margins = [q for q in rows if q.startswith("design: measured vs predicted")]
    assert margins and all(rows[q]["passed"] is True for q in margins)
    # The arm's physics (issues 14, 24): T2, T4, T6 of the physical iiwa in three cases, checked;
    # the nominal T2 within the tolerance (T4 and T6 too since the jerk feed-forward: quick report
    # 0.23 dB / 1.15 deg, 0.34 / 1.84); the tip stiffness, b_min and the
    # workspace beside.
    for j in (2, 4, 6):
        for case in ("nominal", "hand 5 kg", "tool +2 kg"):
            q = f"iiwa7_physical: T{j} at θ_nom, {case} (reported link), 0.01–20 Hz vs paper"
            if case == "nominal":
                assert rows[q]["passed"] in (True, False)
                assert rows[q]["tolerance"] == "≤ 0.5 dB, ≤ 3°"
            else:  # the payload's measured effect, no verdict
                assert rows[q]["passed"] is None
    assert rows["iiwa7_physical: T2 at θ_nom, nominal (reported link), 0.01–20 Hz vs paper"][
        "passed"
    ]
    assert sum(q.startswith("arm stiffness at the tip") for q in rows) == 2
    assert sum(q.startswith("workspace (iiwa7_physical") for q in rows) == 5


def test_markdown_and_html_reports(report):
    out, _ = report
    md = (out / "report.md").read_text()
    assert "| quantity | paper | this project | tolerance | verdict |" in md
    for fig in (
        "stability_17000.png",
        "stability_401.png",
        "transparency_cost_map.png",
        "transparency_allowable_map.png",
        "identification_bode_joints.png",
        "trials_normalised_signals.png",
        "trials_bars.png",
    ):
        assert f"figures/{fig}" in md
        assert (out / "figures" / fig).stat().st_size > 5000
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 10
    assert "figures/empirical_map.png" in md and "Fault scenarios" in md
    assert "figures/poles.png" in md and "figures/design_map.png" in md
    for fig in ("payload_bode", "sensitivity", "workspace_map"):
        assert f"figures/arm_physics_{fig}.png" in md
    assert "The arm's physics and the task's workspace" in md and "Quick mode:" in md
    assert "Every difference from the paper, measured" in md
    assert "Run metadata" in md and "mujoco" in md


def test_existing_output_folder_is_refused(tmp_path):
    out = tmp_path / "full"
    out.mkdir()
    (out / "x").write_text("earlier result")
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd="/",
    )
    assert r.returncode == 2 and "already exists" in r.stderr
    assert (out / "x").read_text() == "earlier result"


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--seed", "-1"], "argument --seed: -1 is outside the allowed range"),
        (["--seed", "x"], "argument --seed: 'x' is not an integer"),
    ],
)
def test_bad_input_leaves_no_folder(tmp_path, args, match):
    out = tmp_path / "D"
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", *args, "--out", str(out)],
        capture_output=True,
        text=True,
        cwd="/",
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and match in lines[0], r.stderr
    assert not out.exists() and not list(tmp_path.iterdir())
