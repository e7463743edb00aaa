"""cobot_drill.recording.video: a trial rendered by MuJoCo offscreen with the AR display, as mp4."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill.errors import InputError
from cobot_drill.recording import hud
from cobot_drill.recording.video import frame_rows, free_camera, hud_image, render_video


@pytest.fixture(scope="module")
def trial_II(robot):
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.control.parameter_sets import get_set
    from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
    from cobot_drill.recording import TrialScene
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    s = get_set("II")
    trial = DrillingTrial(
        robot, AdmittancePair(m=s.m, b=s.b), load_human(), load_material(), load_trial_config()
    )
    outcome = trial.run(0, np.random.default_rng([0, 0]))
    return TrialScene.of(trial), outcome


def test_short_clip_has_the_expected_frames(trial_II, tmp_path):
    import imageio_ffmpeg

    sc, outcome = trial_II
    path = render_video(sc, outcome, tmp_path / "clip.mp4", fps=30, size=(320, 240),
                        start_s=5.0, end_s=5.3)  # fmt: skip
    n_frames, secs = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert n_frames == 10  # floor(0.3 s * 30 fps) + 1
    assert secs == pytest.approx(10 / 30, abs=0.05)
    assert not list(tmp_path.glob(".*part*"))  # the temporary file is gone
    import imageio.v2 as imageio

    frame = imageio.get_reader(path).get_data(0)
    assert frame.shape == (240, 320, 3) and frame.std() > 10  # something was rendered


def test_bad_arguments(trial_II, tmp_path):
    sc, outcome = trial_II
    (tmp_path / "x.mp4").write_bytes(b"")
    for kwargs, match in (
        ({"size": (330, 240)}, "multiples of 16"),
        ({"fps": 0.0}, "fps"),
        ({"start_s": 3.0, "end_s": 2.0}, "time range"),
        ({"end_s": 1e3}, "time range"),
    ):
        with pytest.raises(InputError, match=match):
            render_video(sc, outcome, tmp_path / "v.mp4", **kwargs)
    with pytest.raises(InputError, match=r"new \.mp4"):
        render_video(sc, outcome, tmp_path / "x.mp4")
    with pytest.raises(InputError, match=r"new \.mp4"):
        render_video(sc, outcome, tmp_path / "v.avi")


def test_frame_rows():
    np.testing.assert_array_equal(frame_rows(1000, 500.0, 30.0, 0.0, 0.1), [0, 17, 33, 50])
    assert frame_rows(10, 500.0, 30.0, 0.0, 1.0)[-1] == 9  # clipped to the log


def test_free_camera_looks_at_the_target():
    from cobot_drill.recording.blueprint import Eye

    cam = free_camera(Eye((1.0, -1.0, 1.0), (0.0, 0.0, 0.0)))
    assert cam.distance == pytest.approx(np.sqrt(3))
    assert cam.azimuth == pytest.approx(135.0)  # looking towards -x, +y
    assert cam.elevation == pytest.approx(-np.degrees(np.arcsin(1 / np.sqrt(3))))


def test_hud_image_bars_follow_the_depth():
    img = np.asarray(hud_image(0.002, 0.003, 0.0, 0.010, 0.005, touched=True, active=True))
    assert img.shape == (200, 400, 4)
    row = img[int(hud.BAR_Y + hud.BAR_H / 2)]
    blue = np.all(row[:, :3] == hud.BLUE[:3], axis=1)
    assert blue.sum() == pytest.approx(0.003 * hud.HUD_PX_PER_M, abs=2)  # the shown depth: 90 px
    red = np.all(row[:, :3] == hud.RED[:3], axis=1)
    assert red.sum() == pytest.approx(0.005 * hud.HUD_PX_PER_M, abs=2)
    driving = np.asarray(hud_image(0.0, 0.0, 0.05, 0.010, 0.005, touched=False, active=True))
    assert not np.any(np.all(driving[..., :3] == hud.RED[:3], axis=-1))
