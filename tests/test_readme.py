"""The README's "Your own study" works as written: its Python example runs (in a fresh folder with
the example files), and its command line runs the study with the researcher's own files."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]


def _block(marker: str, lang: str) -> str:
    text = (ROOT / "README.md").read_text()
    after = text.split(marker, 1)[1]
    m = re.search(rf"```{lang}\n(.*?)```", after, re.S)
    assert m, f"no ```{lang} block after {marker}"
    return m.group(1)


def test_the_api_example_runs(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "example.py").write_text(_block("<!-- ci: api example -->", "python"))
    r = subprocess.run(
        [sys.executable, "example.py"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=HANG_GUARD_S,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "prediction for m = 35 kg, b = 1100 N·s/m at the scenario's k_eq" in r.stdout
    assert "40000 + 401 = 40401 N/m" in r.stdout  # the study's own board and operator
    assert "m = 35 kg, b = 1100 N·s/m on mdf: completed" in r.stdout
    assert (tmp_path / "study_trial.png").stat().st_size > 10_000


def test_the_study_command_line_runs_with_own_files(tmp_path):
    """The README's run_drill.py command of the study (one trial, no recording): the prediction
    at the scenario's k_eq, the bounds warning, the 1 kHz controller, the contradiction line, and
    a summary.json that says what was run."""
    import json

    parts = []
    for text in _block("## Your own study", "bash").split("\n"):
        parts.append(text.rstrip("\\").strip())
        if not text.endswith("\\"):
            break
    line = " ".join(parts).split()
    assert line[:2] == ["python", "scripts/run_drill.py"]
    out = tmp_path / "study"
    r = subprocess.run(
        [sys.executable, *line[1:], "--reps", "1", "--no-rerun", "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=HANG_GUARD_S,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    assert "k_eq = k_e + k_h = 40000 + 401 = 40401 N/m" in r.stdout
    assert "outside the analysis' bounds" in r.stdout
    assert "controller at 1000 Hz with H at 10 Hz" in r.stdout
    assert "prediction vs trials:" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    cfg = s["configuration"]
    assert cfg["material"]["name"] == "mdf" and cfg["material"]["k_e_N_per_m"] == 40000.0
    assert cfg["operator"]["m_h_kg"] == 4.0 and cfg["operator"]["reaction_delay_s"] == 0.3
    assert cfg["controller"]["admittance_rate_hz"] == 1000.0
