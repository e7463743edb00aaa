"""The simulated FRI joint position controller: configuration, holding, stiffness, fidelity."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill import THETA_NOM
from cobot_drill.control.jpc import (
    JointPositionController,
    JointTF,
    JPCError,
    ServoGains,
    load_joint_dynamics,
    servo_spectral_radius,
)
from cobot_drill.errors import ConfigError, KinematicsError
from cobot_drill.experiments.stiffness import tcp_stiffness
from cobot_drill.world.sim import ArmSimulator
from conftest import PAPER_T

GOOD_TF = "b1 = 24.0\nb0 = 900.0\na1 = 48.0\na0 = 900.0\n"


def _toml(tmp_path, body: str, name: str = "dyn.toml"):
    p = tmp_path / name
    p.write_text(body)
    return p


def _full_toml(**override: str) -> str:
    parts = []
    for j in range(1, 8):
        parts.append(f"[j{j}]\n" + override.get(f"j{j}", GOOD_TF))
    if "extra" in override:
        parts.append(override["extra"])
    return "\n".join(parts)


@pytest.fixture(scope="module")
def dyn():
    return load_joint_dynamics()


def test_default_file_holds_the_papers_T2_T4_T6(dyn):
    for joint, (b1, b0, a1, a0) in PAPER_T.items():
        tf = dyn.tf(joint)
        assert (tf.b1, tf.b0, tf.a1, tf.a0) == (b1, b0, a1, a0)
    for tf in dyn.tfs:
        assert tf.a1 > 0 and tf.a0 > 0
        assert 2.0 < tf.omega_n / (2 * np.pi) < 20.0  # similar bandwidth, Hz


def test_a_custom_file_loads(tmp_path):
    dyn = load_joint_dynamics(_toml(tmp_path, _full_toml(extra="[servo]\nomega = 250.0\n")))
    assert dyn.servo.omega == 250.0
    assert dyn.tf(3).a0 == 900.0


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (_full_toml(j2="b1 = 1.0\nb0 = 900.0\na1 = 48.0\na0 = -900.0\n"), r"\[j2\]\.a0 = -900\.0"),
        (_full_toml(j2="b1 = 1.0\nb0 = 900.0\na1 = 0.0\na0 = 900.0\n"), r"\[j2\]\.a1 = 0\.0"),
        (_full_toml(j4="b1 = 1.0\nb0 = 900.0\na1 = 48.0\na0 = nan\n"), r"\[j4\]\.a0 = nan"),
        (_full_toml(j4="b1 = 1.0\nb0 = 900.0\na1 = 48.0\na0 = inf\n"), r"\[j4\]\.a0 = inf"),
        (_full_toml(j5="b1 = 1.0\nb0 = 900.0\na1 = 48.0\n"), r"\[j5\]\.a0 is missing"),
        (_full_toml(j5=GOOD_TF + "c = 2.0\n"), r"unknown key 'c'; valid keys: a0, a1, b0, b1"),
        (_full_toml(j6="b1 = 1.0\nb0 = 450.0\na1 = 48.0\na0 = 900.0\n"), r"DC gain"),
        (_full_toml(j6='b1 = 1.0\nb0 = 900.0\na1 = "x"\na0 = 900.0\n'), r"must be a number"),
        (_full_toml(extra="[servo]\nomega = 5000.0\n"), r"\[servo\]\.omega = 5000\.0"),
        (_full_toml(extra="[joint8]\n" + GOOD_TF), r"unknown table 'joint8'"),
        ("[j1]\n" + GOOD_TF, r"missing table \[j2\]"),
    ],
)
def test_bad_dynamics_files_are_rejected(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match):
        load_joint_dynamics(_toml(tmp_path, body))


def test_missing_file_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_joint_dynamics(tmp_path / "nope.toml")


def test_jointtf_validates_direct_construction():
    with pytest.raises(ConfigError, match=r"JointTF\.a1 = -1\.0 is outside the allowed range"):
        JointTF(b1=1.0, b0=1.0, a1=-1.0, a0=1.0)
    tf = JointTF(b1=25.69, b0=749.3, a1=29.04, a0=752.7)
    half = tf.scaled_bandwidth(0.5)
    np.testing.assert_allclose(half.freqresp([1.0, 3.0]), tf.freqresp([2.0, 6.0]), rtol=1e-12)


def test_servo_stability_is_checked(robot, dyn):
    assert servo_spectral_radius(ServoGains(300.0, 1.0)) < 0.85
    unstable = dataclass_replace_servo(dyn, ServoGains(600.0, 2.0))
    with pytest.raises(ConfigError, match="not robustly stable"):
        JointPositionController(robot, unstable)


def dataclass_replace_servo(dyn, servo):
    import dataclasses

    return dataclasses.replace(dyn, servo=servo)


def test_unknown_mode_and_bad_inputs(robot, dyn):
    with pytest.raises(ConfigError, match="valid modes: computed_torque, pd"):
        JointPositionController(robot, dyn, mode="impedance")
    jpc = JointPositionController(robot, dyn)
    with pytest.raises(JPCError, match="reset"):
        jpc.step(THETA_NOM, THETA_NOM, np.zeros(7))
    jpc.reset(THETA_NOM)
    with pytest.raises(JPCError, match="q_ref must be 7 finite numbers"):
        jpc.step(THETA_NOM[:6], THETA_NOM, np.zeros(7))
    with pytest.raises(JPCError, match="qd must be 7 finite numbers"):
        jpc.step(THETA_NOM, THETA_NOM, np.full(7, np.nan))
    with pytest.raises(KinematicsError, match="outside its limits"):
        jpc.reset(THETA_NOM + np.array([0, 3.0, 0, 0, 0, 0, 0]))


@pytest.mark.parametrize("mode", ["computed_torque", "pd"])
def test_holds_theta_nom_against_gravity(robot, dyn, mode):
    sim = ArmSimulator(robot, JointPositionController(robot, dyn, mode=mode))
    sim.reset(THETA_NOM)
    log = sim.run(np.tile(THETA_NOM, (1000, 1)))
    assert not log.saturated.any()
    assert np.abs(log.q[-200:] - THETA_NOM).max() <= 1e-4
    assert np.abs(sim.qd).max() < 1e-4


def test_tcp_stiffness_against_50N_along_x(robot, dyn):
    k = tcp_stiffness(robot, dyn)  # [N/m]
    assert k >= 1e5  # 50 N moves the TCP at most 0.5 mm
    assert 50.0 / k <= 0.5e-3
    # Predicted by the design: Kp / (J M^-1 J^T)_xx at θ_nom (2.15 kg).
    assert k == pytest.approx(dyn.servo.kp * 2.15, rel=0.05)


def test_saturation_is_reported_and_torque_limited(robot, dyn):
    jpc = JointPositionController(robot, dyn)
    sim = ArmSimulator(robot, jpc)
    sim.reset(THETA_NOM)
    ref = np.tile(THETA_NOM, (300, 1))
    ref[:, 5] += 0.5  # a 0.5 rad step on j6 (τ limit 40 N·m)
    log = sim.run(ref)
    assert log.saturated[:, 5].any()
    out = sim.tick(ref[-1])
    assert np.all(np.abs(out.tau) <= robot.tau_max)
    jpc.reset(THETA_NOM)
    out = jpc.step(ref[0], THETA_NOM, np.zeros(7))
    assert out.saturated[5] and out.any_saturated
    assert abs(out.tau[5]) == pytest.approx(robot.tau_max[5])


def _sampled_response(robot, dyn, joint: int, f_hz: float, mode="computed_torque") -> complex:
    """θ_k/θ_ref,k at f_hz from one stepped-sine run (DFT over 3 whole periods)."""
    sim = ArmSimulator(robot, JointPositionController(robot, dyn, mode=mode))
    sim.reset(THETA_NOM)
    per = round(1000 / f_hz)
    n_settle = max(per, 400)
    n = n_settle + 3 * per
    t = np.arange(n) * 1e-3
    ref = np.tile(THETA_NOM, (n, 1))
    ref[:, joint - 1] += np.deg2rad(0.5) * np.sin(2 * np.pi * f_hz * t)
    log = sim.run(ref)
    e = np.exp(-2j * np.pi * f_hz * t[n_settle:])
    y = log.q[n_settle:, joint - 1] - THETA_NOM[joint - 1]
    u = ref[n_settle:, joint - 1] - THETA_NOM[joint - 1]
    return complex(np.sum(y * e) / np.sum(u * e))


@pytest.mark.parametrize("joint", [2, 4, 6])
@pytest.mark.parametrize("f_hz", [1.0, 8.0, 20.0])
def test_sampled_response_follows_T_i(robot, dyn, joint, f_hz):
    H = _sampled_response(robot, dyn, joint, f_hz)
    ratio = H / complex(dyn.tf(joint).freqresp(f_hz))
    assert abs(20 * np.log10(abs(ratio))) < 0.2  # dB (issue tolerance 0.5)
    assert abs(np.degrees(np.angle(ratio))) < 1.0  # deg (issue tolerance 3)


def test_pd_mode_is_only_for_comparison(robot, dyn):
    # Without feed-forward the decentralised PD lags visibly at 20 Hz: documented, not a target.
    H = _sampled_response(robot, dyn, 6, 20.0, mode="pd")
    ratio = H / complex(dyn.tf(6).freqresp(20.0))
    assert abs(np.degrees(np.angle(ratio))) > 3.0


def _numpy_law(jpc, xi, q_ref, q, qd):
    """An independent reference of the rigid law in numpy (one arm, the JPC's map and offsets):
    the prefilter and servo's map, the RNEA, the joints' compensation, the clip; advances ``xi``
    (1, 6n + 1) and returns (tau_cmd, tau, q_des)."""
    import pinocchio as pin

    n = jpc.n
    q_des = xi[:, :n] + jpc.q0[:1]
    xi[:, 3 * n : 4 * n] = xi[:, 2 * n : 3 * n]
    xi[:, 2 * n : 3 * n], xi[:, 4 * n : 5 * n], xi[:, 5 * n : 6 * n] = q_ref, q, qd
    out = np.dot(xi, jpc._LT) + jpc._offs[:1]
    xi[:, : 2 * n] = out[:, : 2 * n]
    acc = out[0, 2 * n : 3 * n]
    tau = pin.rnea(jpc.robot.pin_model, jpc.robot.pin_model.createData(), q[0], qd[0], acc)
    if jpc.physics is not None:
        vb = out[0, 3 * n :]
        _, hc, fv, fc, kc = jpc._P
        tau = tau + hc * acc
        tau = tau + (fv * vb + np.clip(kc * vb, -fc, fc))
    return tau, np.maximum(np.minimum(tau, jpc.tau_max), -jpc.tau_max), q_des[0]


@pytest.mark.parametrize("physical", [False, True])
def test_the_kernels_are_the_numpy_law_in_every_row(robot, dyn, physical):
    """One arm (B = 1) and each row of a batch of two (each its own inputs) against the law in
    numpy (:func:`_numpy_law`), bit for bit over 200 ticks of random references and
    measurements (rigid joints, computed torque, with and without the joints' armature and
    friction compensation)."""
    import dataclasses

    from cobot_drill.model import robots as R

    r = robot
    if physical:
        spec = R.load_robot_spec("iiwa7_physical")
        rigid = spec.physics.replaced(elasticity=False)
        r = R.build_robot(dataclasses.replace(spec, physics=rigid))
    d = load_joint_dynamics(r.joint_dynamics, r.n_joints)
    one, two = JointPositionController(r, d), JointPositionController(r, d, batch=2)
    one.reset(THETA_NOM)
    two.reset(THETA_NOM)
    xi = [one._xi[:1].copy() for _ in range(3)]  # the reference's states: one, two's rows
    rng = np.random.default_rng(7)
    q_ref, q, qd = np.zeros((2, 7)), np.zeros((2, 7)), np.zeros((2, 7))
    for _ in range(200):
        q_ref[:] = THETA_NOM + 0.01 * rng.standard_normal((2, 7))
        q[:] = THETA_NOM + 0.01 * rng.standard_normal((2, 7))
        qd[:] = 0.1 * rng.standard_normal((2, 7))
        one.compute(q_ref[:1], q[:1], qd[:1])
        two.compute(q_ref, q, qd)
        for jpc, i, x in ((one, 0, xi[0]), (two, 0, xi[1]), (two, 1, xi[2])):
            tau_cmd, tau, q_des = _numpy_law(one, x, q_ref[i : i + 1], q[i : i + 1], qd[i : i + 1])
            np.testing.assert_array_equal(jpc.tau_cmd_buffer[i], tau_cmd)
            np.testing.assert_array_equal(jpc.tau_buffer[i], tau)
            np.testing.assert_array_equal(jpc.q_des_buffer[i], q_des)


def test_peaks_are_the_samples_running_maxima(robot, dyn):
    """compute(..., j_sample): peaks_buffer holds max |τ_cmd| and max |q̇| over the sample's ticks
    so far (restarted at j = 0), per arm of a batch of two (iiwa7)."""
    jpc = JointPositionController(robot, dyn, batch=2)
    jpc.reset(THETA_NOM)
    rng = np.random.default_rng(11)
    want = np.zeros((2, 14))
    for j in (0, 1, 2, 0, 1):
        q_ref = THETA_NOM + 0.01 * rng.standard_normal((2, 7))
        q = THETA_NOM + 0.01 * rng.standard_normal((2, 7))
        qd = rng.standard_normal((2, 7))
        jpc.compute(q_ref, q, qd, j)
        now = np.abs(np.hstack([jpc.tau_cmd_buffer, qd]))
        want = now if j == 0 else np.maximum(want, now)
        np.testing.assert_array_equal(jpc.peaks_buffer, want)
    peaks = jpc.peaks_buffer.copy()
    jpc.compute(q_ref, q, 2.0 * qd)  # without j_sample: the maxima are left alone
    np.testing.assert_array_equal(jpc.peaks_buffer, peaks)


@pytest.mark.parametrize(
    "robot_name, mode",
    [("iiwa7", "computed_torque"), ("iiwa7", "pd"), ("panda_physical", "computed_torque")],
)
def test_a_held_row_keeps_its_torques(robot_name, mode):
    """follow([0]) on a batch of two (rigid joints): row 1 is held, its tau_cmd and tau those of
    its last compute, tick after tick (in PD mode M0·a and on panda_physical the joints'
    compensation h·c·a + friction were added again to the held torque every tick: iiwa7 PD
    342.7 N·m, panda_physical 3.08 N·m off after five ticks); row 0 computes on."""
    from cobot_drill import load_robot

    r = load_robot(robot_name)
    d = load_joint_dynamics(r.joint_dynamics, r.n_joints)
    jpc, alone = (JointPositionController(r, d, mode, batch=B) for B in (2, 1))
    q0 = np.asarray(r.q_nom)
    jpc.reset(q0)
    alone.reset(q0)
    q, qd = np.tile(q0, (2, 1)), np.full((2, r.n_joints), 0.05)
    for k in range(8):
        if k == 3:
            jpc.follow([0])
            held = jpc.tau_cmd_buffer[1].copy(), jpc.tau_buffer[1].copy()
        jpc.compute(q + 0.01, q, qd, 0)
        alone.compute(q[:1] + 0.01, q[:1], qd[:1], 0)
        np.testing.assert_array_equal(jpc.tau_cmd_buffer[0], alone.tau_cmd_buffer[0])
        if k >= 3:
            np.testing.assert_array_equal(jpc.tau_cmd_buffer[1], held[0])
            np.testing.assert_array_equal(jpc.tau_buffer[1], held[1])
