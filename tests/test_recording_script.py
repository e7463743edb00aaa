"""scripts/run_drill.py writes one .rrd per trial by default; --no-rerun skips them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from rerun.chunk import RrdReader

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


def test_run_drill_writes_rrd_by_default_and_skips_with_no_rerun(tmp_path):
    out = tmp_path / "rec"
    r = _run("--set", "II", "--reps", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "recorded 1 trial(s)" in r.stdout
    assert sorted(p.name for p in out.glob("*.rrd")) == ["trial_00.rrd"]
    assert RrdReader(out / "trial_00.rrd").blueprints()
    out2 = tmp_path / "norec"
    r = _run("--set", "II", "--reps", "1", "--no-rerun", "--out", str(out2))
    assert r.returncode == 0, r.stderr
    assert not list(out2.glob("*.rrd")) and (out2 / "summary.json").exists()
