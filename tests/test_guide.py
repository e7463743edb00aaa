"""The hand-guiding task and the tilted board (issue 27 item 6), on the ideal iiwa7: the guide
completes with the bit on the hole, its effort E_h is the work of the 3-D handle force, a batch
runs each guided trial bit for bit as alone, the tilted board is drilled along its normal."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import signal

from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.safety import oscillation_highpass
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError, InputError
from cobot_drill.experiments.guide import GuideConfig, load_guide_config, task_geometry
from cobot_drill.experiments.metrics import compute_metrics
from cobot_drill.experiments.trial import DrillingTrial, TrialBatch, load_trial_config
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robots import load_named_robot
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

ROBOT = "iiwa7"
SET_II = AdmittancePair(20.0, 900.0)
#: The cutting face's half size across the hole [m] (drilling_scene.xml: 6 mm).
FACE_HALF_M = 0.006


@pytest.fixture(scope="module")
def setup():
    return load_named_robot(ROBOT), load_human(), load_material("strand_board"), load_trial_config()


def _trial(setup, tilt=0.0, guide=True, B=1):
    robot, human, material, cfg = setup
    cfg = dataclasses.replace(cfg, board_tilt_deg=tilt)
    g = load_guide_config() if guide else None
    return TrialBatch(robot, [SET_II] * B, [human] * B, [material] * B, cfg, guide=g)


@pytest.fixture(scope="module")
def guided(setup):
    t = _trial(setup)
    return t, t.run_all([0], [np.random.default_rng([0, 0])])[0]


def test_the_guided_trial_reaches_the_hole_and_drills_it(guided):
    t, o = guided
    m = compute_metrics(o, 0)
    assert o.completed and m.safety_stop is None
    assert abs(m.depth_mm - 5.0) < 0.5  # the operator's target, 5 mm (human.toml)
    # the tip started 100, 60 mm off the axis (guide.toml) and met the face well within it
    assert o.log.axes["x_axes"][0] @ t.geometry.frame[1:].T == pytest.approx(
        t.geometry.frame[1:] @ t.geometry.hole_point + [0.10, 0.06], abs=1e-6
    )
    assert m.lateral_error_at_contact_mm < FACE_HALF_M * 1e3 / 2
    assert m.path_deviation_max_mm > 0 and m.A_V_lateral > 0 and m.mean_F_h_lateral_drive > 0


def test_E_h_is_the_work_of_the_3d_handle_force(guided):
    _, o = guided
    ax, dt = o.log.axes, 1.0 / o.rate_hz
    E = np.cumsum(np.einsum("ij,ij->i", ax["F_h_axes"], ax["v_axes"])) * dt
    np.testing.assert_allclose(o.log["E_h"], E, rtol=1e-9, atol=1e-9)
    # the scalar signals are the components along d (the task frame's first axis)
    np.testing.assert_array_equal(o.log["F_h"], ax["F_h_axes"][:, 0])
    np.testing.assert_array_equal(o.log["x"], ax["x_axes"][:, 0])


def test_the_recording_and_the_video_draw_the_forces_in_3d(guided):
    from cobot_drill.recording.trial import force_vectors

    t, o = guided
    ax, frame = o.log.axes, t.geometry.frame
    for name in ("F_int", "F_h"):  # the video drew these along base x with the d component only
        F = force_vectors(o, name)
        np.testing.assert_allclose(F @ frame.T, ax[f"{name}_axes"], atol=1e-9)
        assert np.max(np.linalg.norm(F[:, 1:], axis=1)) > 10.0  # the hand pulls across d
    # the contact force: the board's push on the bit, against d (as in the paper's task)
    np.testing.assert_array_equal(
        force_vectors(o, "F_contact"), np.outer(-o.log["F_contact"], t.geometry.direction)
    )


def test_a_batch_runs_each_guided_trial_as_alone(setup, guided):
    robot, human, material, cfg = setup
    _, alone0 = guided
    t = _trial(setup, B=2)
    both = t.run_all([0, 0], [np.random.default_rng([0, 0]), np.random.default_rng([1, 0])])
    alone1 = DrillingTrial(robot, SET_II, human, material, cfg, guide=load_guide_config()).run(
        0, np.random.default_rng([1, 0])
    )
    for a, b in ((alone0, both[0]), (alone1, both[1])):
        np.testing.assert_array_equal(a.log.data, b.log.data)
        np.testing.assert_array_equal(a.log.qpos, b.log.qpos)
        for k in a.log.axes:
            np.testing.assert_array_equal(a.log.axes[k], b.log.axes[k])


def test_the_tilted_board_is_drilled_along_its_normal(setup):
    t = _trial(setup, tilt=20.0, guide=False)
    o = t.run_all([1], [np.random.default_rng([0, 1])])[0]
    m = compute_metrics(o, 1)
    assert o.completed and abs(m.depth_mm - 5.0) < 0.5
    d = t.geometry.direction
    assert d == pytest.approx([np.cos(np.radians(20)), np.sin(np.radians(20)), 0.0])
    # the clamped stage held the hole in front of the bit under the thrust's component along it
    wp, data = t.workpieces[0], t.sims[0].data
    assert abs(data.qpos[wp.stage_qadr] - wp.stage_target(1)) < 1e-4
    # the tool turned with the board: the bit along d at the end
    R = t.kin.fk(o.log.q[-1], t.robot.tcp_site)[1]
    R0 = t.kin.fk(t.robot.q_nom, t.robot.tcp_site)[1]
    assert np.degrees(np.arccos(np.clip((R @ R0.T)[0, 0], -1, 1))) == pytest.approx(20.0, abs=1.5)


def test_a_turned_board_starts_a_trial_with_its_faces_at_rest(setup):
    # the cutting faces are undamped (b_e = 0); on a turned board their axis has a component along
    # the stage's rail, so a drilled face left ringing about its depth shook the stage and the face
    # to drill next (the paper's task at 20 deg before the fix, the holes of one board in turn:
    # hole 2 6.12 mm with 5 contact losses, hole 3 6.97 mm; on a fresh board 5.07, 5.10 mm)
    t = _trial(setup, tilt=20.0, guide=False)
    wp, model, data = t.workpieces[0], t.models[0], t.sims[0].data
    wp.depth[0] = model.qpos_spring[wp.qadr[0]] = 0.005  # hole 0 drilled 5 mm
    t.stage_ys[0] = wp.stage_target(0)  # the stage slides the board from hole 0 to hole 1
    t._settle([1])
    off = data.qpos[wp.qadr] - model.qpos_spring[wp.qadr]
    # the stage's slide itself leaves 0.099 mm (iiwa7, 20 deg)
    assert np.max(np.abs(off)) < 2e-4


def test_an_unreachable_start_or_an_own_task_frame_is_refused(setup):
    robot, human, material, cfg = setup
    kin = Kinematics(robot)
    with pytest.raises(ConfigError, match="cannot reach the task"):
        task_geometry(kin, -30.0, GuideConfig(0.3, (-0.15, -0.15)))
    own = ControllerSpec(axis_modes=("admittance", "admittance", "held"))
    with pytest.raises(ConfigError, match="task frame themselves"):
        TrialBatch(robot, [SET_II], [human], [material], cfg, own, guide=GuideConfig())
    with pytest.raises(ConfigError, match="start_lateral_m"):
        GuideConfig(start_lateral_m=(0.1,))


def test_a_controller_not_free_along_d_is_refused(setup, tmp_path):
    """The operator and the board act along d (base x): a controller freeing y first ran (iiwa7,
    35 kg, 1100 N*s/m, seed 0) to the 25 s limit at 0.00 mm, one with task axis 0 along -x to
    10.00 mm not completed; a trial refuses both, naming the file."""
    from cobot_drill.experiments.api import run_trial

    robot, human, material, cfg = setup
    y_first = ControllerSpec(task_axes=((0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)))
    y_free = ControllerSpec(axis_modes=("held", "admittance", "held"))
    for spec in (y_first, y_free):
        with pytest.raises(ConfigError, match=r"axis_modes\[0\] 'admittance'"):
            TrialBatch(robot, [SET_II], [human], [material], cfg, spec)
    own = tmp_path / "minus_x.toml"
    own.write_text(
        "[controller]\ntask_axes = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]\n"
    )
    with pytest.raises(ConfigError, match="task_axes must be") as exc:
        run_trial(35.0, 1100.0, controller=str(own), robot=ROBOT)
    assert str(exc.value).startswith(f"{own.resolve()}: "), exc.value


def test_a_lateral_pair_sets_the_admittance_across_d(setup):
    g = GuideConfig(lateral_pair=(5.0, 150.0))
    assert g.admittance(20.0, 900.0) == ((20.0, 5.0, 5.0), (900.0, 150.0, 150.0))
    assert GuideConfig().admittance(20.0, 900.0) == ((20.0,) * 3, (900.0,) * 3)
    with pytest.raises(ConfigError, match=r"lateral_pair = \[5.0\] must be \[m, b\]"):
        GuideConfig(lateral_pair=(5.0,))
    with pytest.raises(ConfigError, match=r"lateral_pair m = 0\.001 is outside"):
        GuideConfig(lateral_pair=(0.001, 150.0))
    robot, human, material, cfg = setup
    t = TrialBatch(robot, [SET_II], [human], [material], cfg, guide=g)
    adm = t.diagram.admittance.ctrl
    assert [p.M for p in adm.pairs] == [((20.0, 0.0, 0.0), (0.0, 5.0, 0.0), (0.0, 0.0, 5.0))]


def test_the_command_line_runs_the_guide_and_refuses_bad_input(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = str(Path(__file__).parents[1] / "scripts" / "run_drill.py")
    out = tmp_path / "run"
    run = [sys.executable, script, "--set", "II"]
    r = subprocess.run([*run, "--task", "guide", "--reps", "1", "--no-rerun", "--out", str(out)],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    t = s["trials"][0]
    assert t["completed"] and t["lateral_error_at_contact_m"] < FACE_HALF_M / 2
    assert s["configuration"]["task"]["guide"]["start_back_m"] == 0.15
    assert "MIMO" in s["prediction_mimo"] and "stable" in s["prediction_mimo"]
    assert {"F_h_axes", "v_axes"} <= set(np.load(out / "trial_00.npz").files)
    bad = tmp_path / "bad.toml"
    bad.write_text("[guide]\nstart_back_m = 0.5\n")
    for args, msg in (
        (["--tilt", "45"], "--tilt: 45 is outside"),
        (["--guide", "guide"], "--guide needs --task guide"),
        (["--task", "guide", "--guide", str(bad)], "start_back_m = 0.5 is outside"),
    ):
        r = subprocess.run([*run, *args, "--out", str(tmp_path / "x")], capture_output=True,
                           text=True)  # fmt: skip
        assert r.returncode == 2 and msg in r.stderr.splitlines()[0], r.stderr
        assert not (tmp_path / "x").exists()


def test_the_command_line_refuses_an_unreachable_task_before_any_work(tmp_path):
    # it printed the prediction (and the task line) first, then the error
    import subprocess
    import sys
    from pathlib import Path

    script = str(Path(__file__).parents[1] / "scripts" / "run_drill.py")
    far = tmp_path / "far.toml"
    far.write_text("[guide]\nstart_back_m = 0.3\nstart_lateral_m = [-0.15, -0.15]\n")
    own = tmp_path / "own_frame.toml"
    own.write_text('[controller]\naxis_modes = ["admittance", "admittance", "held"]\n')
    y_free = tmp_path / "y_free.toml"
    y_free.write_text('[controller]\naxis_modes = ["held", "admittance", "held"]\n')
    for args, msg in (
        (["--task", "guide", "--guide", str(far), "--tilt", "-30"], "iiwa7 cannot reach the task"),
        (["--tilt", "10", "--controller", str(own)], "set the controller's task frame"),
        (["--controller", str(y_free)], f"{y_free.resolve()}: a drilling trial drives along"),
    ):
        r = subprocess.run([sys.executable, script, "--set", "II", "--robot", ROBOT, *args, "--out",
                            str(tmp_path / "x")], capture_output=True, text=True)  # fmt: skip
        assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
        assert msg in r.stderr.splitlines()[0] and len(r.stderr.splitlines()) == 1, r.stderr
        assert not (tmp_path / "x").exists()


def test_the_safety_layer_watches_every_admittance_controlled_axis(setup):
    """A light lateral admittance (5 kg, 150 N·s/m) under the operator's delayed reach oscillates
    across d (150 mm/s when only d was watched): the stop comes from a lateral axis."""
    robot, human, material, cfg = setup
    g = GuideConfig(lateral_pair=(5.0, 150.0))
    t = TrialBatch(robot, [SET_II], [human], [material], cfg, guide=g)
    o = t.run_all([0], [np.random.default_rng([0, 0])])[0]
    assert o.stop is not None and o.stop.reason.value == "growing_oscillation"
    assert o.stop.detail.endswith("along task axis 2 of 3"), o.stop.detail  # along the board
    assert o.stop_time < 3.0
    # the safety layer's band (above 3 Hz) over the last window: larger across d than along it
    b, a = oscillation_highpass(o.rate_hz)
    hp = signal.lfilter(b, a, o.log.axes["v_axes"], axis=0)[-round(0.2 * o.rate_hz) :]
    rms = np.sqrt(np.mean(hp**2, axis=0))
    assert rms[1] > 1.3 * rms[0], rms


def test_the_api_runs_the_guide_as_the_trial_batch(guided):
    from cobot_drill.experiments.api import run_trial

    _, o = guided
    r = run_trial(20.0, 900.0, guide="guide", robot=ROBOT, seed=0)
    np.testing.assert_array_equal(r.outcome.log.data, o.log.data)
    assert r.guide == load_guide_config()
    with pytest.raises(
        InputError, match=r"tilt_deg = 50(\.0)? is outside the allowed range \[-30, 30\]"
    ):
        run_trial(20.0, 900.0, tilt_deg=50.0, robot=ROBOT)


def test_an_empty_guide_name_is_a_config_error():
    with pytest.raises(ConfigError, match="needs a name or path, not ''"):
        load_guide_config("")


def test_the_safety_layer_checks_the_tcp_speed_over_every_axis(setup):
    """Each axis within 0.25 m/s, the TCP speed beyond it: the 3-D speed stops the loop (and a
    slower loop of the same batch runs on)."""
    from cobot_drill.control.safety import SafetyLimits, StopReason
    from cobot_drill.loop.blocks import Safety
    from cobot_drill.loop.scheduler import Block, Loop, Rate

    robot = setup[0]
    n = robot.n_joints

    class Feed(Block):
        rate = Rate.SAMPLE
        outputs = ("v_axes", "F_int_axes", "tau_abs", "qd_abs")

        def declare(self, bus):
            self.v = bus.add("v_axes", (3,))
            for name, shape in (("F_int_axes", (3,)), ("tau_abs", (n,)), ("qd_abs", (n,))):
                bus.add(name, shape)

        def update(self, k, j):
            self.v[0] = 0.2  # |v| = 0.346 m/s
            self.v[1] = 0.1  # |v| = 0.173 m/s

    safety = Safety(SafetyLimits(), robot, 500.0, axes=3)
    loop = Loop([Feed(), safety], 1, 2)
    loop.reset()
    loop.run(3)
    assert list(safety.stopped) == [True, False]
    stop = safety.stops[0]
    assert (
        stop.reason is StopReason.TCP_SPEED
        and "0.346 m/s beyond 0.25 m/s over the 3" in stop.detail
    )
    assert safety.stop_time[0] == 0.0
