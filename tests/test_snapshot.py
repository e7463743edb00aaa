"""scripts/snapshot.py and cobot_drill.recording.snapshot: screenshots of a recording in the real
Rerun viewer (headless).

The bad-input tests need no viewer. The slow test renders a set II trial's recording at its
driving, penetration and withdrawal moments and checks that the pictures are not blank and that
the AR display is drawn as the paper's figure (canvas, green circle, red/white/blue bars).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from cobot_drill.errors import InputError
from cobot_drill.recording import hud
from cobot_drill.recording.snapshot import (
    RecordingSpan,
    check_times,
    recording_span,
    snapshot_name,
)
from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "snapshot.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        capture_output=True,
        text=True,
        cwd="/",
        timeout=HANG_GUARD_S,
    )


@pytest.fixture(scope="module")
def tiny_rrd(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("snap") / "tiny.rrd"
    rec = rr.RecordingStream("test", recording_id="tiny", send_properties=False)
    rec.save(path)
    rec.send_columns(
        "/x",
        indexes=[rr.TimeColumn("sim_time", duration=np.array([0, 500, 1000], "timedelta64[ms]"))],
        columns=rr.Scalars.columns(scalars=[0.0, 1.0, 2.0]),
    )
    rec.disconnect()
    return path


def test_recording_span_and_times(tiny_rrd, tmp_path):
    span = recording_span(tiny_rrd)
    assert span == RecordingSpan(0.0, 1.0)
    assert check_times([0.0, 0.25, 1.0], span) == (0.0, 0.25, 1.0)
    for bad in ([], [1.5], [-0.1], [float("nan")]):
        with pytest.raises(InputError):
            check_times(bad, span)
    text = tmp_path / "not.rrd"
    text.write_text("hello")
    with pytest.raises(InputError, match="not a readable Rerun recording"):
        recording_span(text)
    assert snapshot_name(6.0) == "t006.000s.png" and snapshot_name(-0.5) == "tm00.500s.png"


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["{missing}", "--at", "0.5"], "no such recording file"),
        (["{rrd}", "--at", "3.0"], "outside the recording"),
        (["{text}", "--at", "0.5"], "not a readable Rerun recording"),
        (["{rrd}", "--at", "0.5", "--window", "big"], "expected WIDTHxHEIGHT"),
        (["{rrd}", "--at", "0.5", "--window", "50x50"], "outside 100..8000"),
        (["{rrd}"], "required: --at"),
    ],
)
def test_bad_input_one_line_exit_2_no_output(tiny_rrd, tmp_path, args, match):
    text = tmp_path / "text.rrd"
    text.write_text("not a recording")
    out = tmp_path / "shots"
    subst = {"missing": str(tmp_path / "nope.rrd"), "rrd": str(tiny_rrd), "text": str(text)}
    r = _run(*[a.format(**subst) for a in args], "--out", str(out))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], r.stderr
    assert r.stdout == "" and not out.exists()
    assert not list(tmp_path.glob(".shots.*"))  # no temporary folder left either


def test_existing_output_folder_is_refused(tiny_rrd, tmp_path):
    out = tmp_path / "shots"
    out.mkdir()
    r = _run(str(tiny_rrd), "--at", "0.5", "--out", str(out))
    assert r.returncode == 2 and "already exists" in r.stderr
    assert not any(out.iterdir())


def _near(img: np.ndarray, rgb, tol: int = 8) -> np.ndarray:
    return np.all(np.abs(img[..., :3].astype(int) - np.array(rgb)) <= tol, axis=-1)


@pytest.mark.slow
def test_snapshots_of_a_trial_show_the_scene_plots_and_the_ar_display(robot, tmp_path):
    from PIL import Image

    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.control.parameter_sets import get_set
    from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
    from cobot_drill.recording import TrialScene, record_trial
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    s = get_set("II")
    trial = DrillingTrial(
        robot, AdmittancePair(m=s.m, b=s.b), load_human(), load_material(), load_trial_config()
    )
    outcome = trial.run(0, np.random.default_rng([0, 0]))
    rrd = record_trial(TrialScene.of(trial), outcome, tmp_path / "trial_00.rrd", recording_id="t")
    t_contact = float(outcome.log["t"][np.argmax(outcome.log["phase"] >= 1)])
    t_withdraw = float(outcome.log["t"][np.argmax(outcome.log["phase"] >= 2)])
    moments = {"driving": 0.5 * t_contact, "penetration": t_contact + 1.5,
               "withdrawal": t_withdraw + 0.5}  # fmt: skip
    out = tmp_path / "shots"
    r = _run(str(rrd), "--at", *(f"{t:.3f}" for t in moments.values()), "--out", str(out))
    assert r.returncode == 0, r.stderr
    pngs = [Path(p) for p in r.stdout.split()]
    assert [p.name for p in pngs] == [snapshot_name(round(t, 3)) for t in moments.values()]
    assert (out / "viewer.log").exists()
    for (moment, _), png in zip(moments.items(), pngs, strict=True):
        img = np.asarray(Image.open(png).convert("RGB"))
        assert img.shape == (1000, 1600, 3)
        # not blank: many colours, contrast
        assert img.std() > 20 and len(np.unique(img.reshape(-1, 3), axis=0)) > 500, moment
        # the AR display's canvas: a 2:1 panel in its own colour
        canvas = _near(img, hud.CANVAS[:3], 3)
        assert canvas.sum() > 40_000, moment
        rows, cols = canvas.sum(axis=1), canvas.sum(axis=0)  # the panel: its rows and columns
        ys, xs = np.flatnonzero(rows > 0.5 * rows.max()), np.flatnonzero(cols > 0.5 * cols.max())
        x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
        assert 1.8 < (x1 - x0) / (y1 - y0) < 2.2, moment
        panel = img[y0 : y1 + 1, x0 : x1 + 1]
        r, g, b = (panel[..., i].astype(int) for i in range(3))
        green = (g > r + 80) & (g > b + 60)  # the shaded disc of the green circle
        assert green.sum() > 300, moment  # the controller is active
        bars = {c: _near(panel, getattr(hud, c)[:3]).sum() for c in ("RED", "WHITE", "BLUE")}
        if moment == "driving":
            assert bars["RED"] < 50 and bars["BLUE"] < 50, bars
        else:  # filled bars, not outlines: each bar's area as drawn (panel px per canvas px)
            k = int(np.argmin(np.abs(outcome.log["t"] - moments[moment])))
            scale2 = ((x1 - x0 + 1) / hud.HUD_WIDTH) * ((y1 - y0 + 1) / hud.HUD_HEIGHT)
            px = hud.HUD_PX_PER_M * scale2
            target = outcome.target_depth
            # the blue bar is the depth the display shows (hud.blue_bar of shown_depth), which
            # in withdrawal falls below the hole's as the tip backs out
            blue = outcome.log["display_depth"][k] * (hud.BAR_H - 2 * hud.BLUE_INSET) * px
            expected = {
                "RED": (0.010 - target) * hud.BAR_H * px,
                "WHITE": target * hud.BAR_H * px - blue,
                "BLUE": blue,
            }
            # (the white's visible part loses most to the outlines drawn over the bars)
            for c, area in expected.items():
                rel = 0.35 if c == "WHITE" else 0.2
                assert bars[c] == pytest.approx(area, rel=rel), (moment, c, bars, expected)
