"""cobot_drill.recording.sweep: identification sweeps recorded (reference vs response per joint and
frequency), and the re-run reproduces the measured H exactly."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import RrdReader

from cobot_drill import THETA_NOM
from cobot_drill.control.jpc import RATE_HZ, load_joint_dynamics
from cobot_drill.identification import SweepConfig, run_sweep
from cobot_drill.identification.sweep import plan_experiments
from cobot_drill.model.robots import load_named_robot
from cobot_drill.recording.sweep import record_sweep


def test_sweep_recording(robot, tmp_path):
    rr.set_strict_mode(True)
    try:
        cfg = SweepConfig(
            joints=(6,), fmin=2.0, fmax=20.0, nfreq=4, multisine_below_hz=0.0, workers=1
        )
        dyn = load_joint_dynamics()
        q0 = robot.check_configuration(THETA_NOM)
        sweep = run_sweep(
            cfg, dyn, q0, q_lower=robot.q_lower, q_upper=robot.q_upper, robot_name="iiwa7"
        )
        path, dev = record_sweep(
            sweep,
            dyn,
            tmp_path / "sweeps.rrd",
            q_lower=robot.q_lower,
            q_upper=robot.q_upper,
            robot_name="iiwa7",
        )
    finally:
        rr.set_strict_mode(False)
    assert dev == 0.0  # deterministic re-run: the recorded signals are the measured ones
    exps = plan_experiments(cfg, q0, dyn, robot.q_lower, robot.q_upper)
    paths = {str(p) for p in RrdReader(path).store().schema().entity_paths()}
    refs = sorted(p for p in paths if p.startswith("/sweep/j6/") and p.endswith("/reference"))
    assert len(refs) == len(exps) == 4
    assert {p.replace("/reference", "/response") for p in refs} <= paths
    assert RrdReader(path).blueprints()
    # The reference of one experiment equals its planned excitation at the recorded times.
    e = exps[0]
    label = f"sine_{e.f0:.4g}Hz".replace(".", "p")
    t, v = [], []
    for ch in RrdReader(path).stream():
        if str(ch.entity_path) == f"/sweep/j6/{label}/reference":
            rb = ch.to_record_batch()
            if "sim_time" in rb.schema.names:
                t += rb.column("sim_time").cast(pa.int64()).to_pylist()
                v += [x[0] for x in rb.column("Scalars:scalars").to_pylist()]
    t = np.asarray(t) * 1e-9
    assert len(t) > 100
    np.testing.assert_allclose(v, e.excitation(np.round(t * RATE_HZ) / RATE_HZ), atol=1e-12)


def test_sweep_recording_elastic_arm(tmp_path):
    """An elastic arm's experiments return the link's response too; the re-run reproduces H."""
    robot = load_named_robot("iiwa7_physical")
    cfg = SweepConfig(joints=(6,), fmin=2.0, fmax=20.0, nfreq=4, multisine_below_hz=0.0, workers=1)
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    q0 = robot.check_configuration(robot.q_nom)
    lim = dict(q_lower=robot.q_lower, q_upper=robot.q_upper, robot_name=robot.name)
    sweep = run_sweep(cfg, dyn, q0, **lim)
    _, dev = record_sweep(sweep, dyn, tmp_path / "sweeps.rrd", **lim, robot=robot)
    assert dev == 0.0


def test_sweep_recording_of_a_robot_built_in_code(tmp_path):
    """A robot no file names (iiwa7_physical, its joints half as stiff): the re-run is of that
    model (robot=), not a reload by name, and reproduces H."""
    import dataclasses

    from cobot_drill.identification.sensitivity import stiffness_variant
    from cobot_drill.model.robots import build_robot, load_robot_spec

    spec = stiffness_variant(load_robot_spec("iiwa7_physical"), 0.5)
    robot = build_robot(dataclasses.replace(spec, name="iiwa7_physical_soft"))
    cfg = SweepConfig(joints=(2,), fmin=2.0, fmax=20.0, nfreq=4, multisine_below_hz=0.0, workers=1)
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    lim = dict(q_lower=robot.q_lower, q_upper=robot.q_upper, robot_name=robot.name)
    sweep = run_sweep(cfg, dyn, robot.q_nom, **lim, robot=robot)
    _, dev = record_sweep(sweep, dyn, tmp_path / "sweeps.rrd", **lim, robot=robot)
    assert dev == 0.0
