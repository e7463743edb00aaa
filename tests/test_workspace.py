"""The task's workspace (issue 14, item 5): its poses, k_i and G along the axis at each, and the
robust region over them; the script's bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cobot_drill.analysis import Corner
from cobot_drill.analysis.workspace import (
    HOLE_Y_M,
    pose_terms,
    robust_at_poses,
    robust_corners,
    select_poses,
    task_poses,
    workspace_map,
)
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.errors import KinematicsError
from cobot_drill.identification.plant import jacobian_k, sim_loop
from cobot_drill.model.kinematics import Kinematics

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "workspace_map.py"


@pytest.fixture(scope="module")
def poses(robot):
    return task_poses(robot)


def test_task_poses_hold_the_tool_and_reach_their_targets(robot, poses):
    ps, dropped = poses
    kinds = {p.kind for p in ps}
    assert kinds == {"drive", "hole", "grid"} and not dropped
    assert sum(p.kind == "hole" for p in ps) == len(HOLE_Y_M)
    kin = Kinematics(robot)
    p_nom, R_nom = kin.fk(robot.q_nom, robot.tcp_site)
    for p in ps:
        pos, R = kin.fk(p.q, robot.tcp_site)
        np.testing.assert_allclose(pos - p_nom, p.offset_m, atol=1e-8)
        np.testing.assert_allclose(R, R_nom, atol=1e-8)
    assert ps[0].offset_m[0] == pytest.approx(-0.095)  # the trial's start: 95 mm behind


def test_a_pose_beyond_the_reach_is_dropped(robot):
    ps, dropped = task_poses(robot, [("grid", "far", (0.2, 0.0, 0.0))])
    assert not ps and dropped[0][0] == "far"


def test_pose_terms_at_theta_nom_are_the_tips(robot):
    t = pose_terms(robot, load_joint_dynamics(), robot.q_nom)
    np.testing.assert_allclose(t.k_tip, jacobian_k(robot, site=robot.tcp_site), atol=1e-12)
    assert sum(t.k_tip) == pytest.approx(1.0, abs=1e-9)
    assert set(t.G_tip.k) == {2, 4, 6}
    assert 120.0 < t.phase_margin_deg < 140.0


def test_workspace_map_is_the_per_pose_analysis(robot, poses):
    ps = poses[0][:2]
    dyn = load_joint_dynamics()
    terms = [pose_terms(robot, dyn, p.q) for p in ps]
    loops = {}

    def loop_at(p, k):
        key = (p.label, k)
        if key not in loops:
            from cobot_drill.identification.plant import SimPlantOptions

            loops[key] = sim_loop(
                robot,
                SimPlantOptions(
                    multibody=False,
                    contact=False,
                    board_mass=False,
                    sampled=False,
                    sensor_timing=False,
                ),
                q0=p.q,
            )
        return loops[key]

    m, b = np.array([10.0, 50.0]), np.geomspace(100.0, 3000.0, 12)
    w = workspace_map(ps, terms, loop_at, masses=(20.0,), m_grid=m, b_grid=b)
    corners, k_eqs = robust_corners()
    for i, p in enumerate(ps):
        expect = max(loop_at(p, k).lowest_stable_b(20.0, corners, k) for k in k_eqs)
        assert w.b_min[i, 0] == pytest.approx(expect)
        st = np.ones((2, 12), dtype=bool)
        for k in k_eqs:
            for c in corners:
                st &= np.array([[loop_at(p, k).stable(mi, bi, c, k) for bi in b] for mi in m])
        assert np.array_equal(w.robust[i], st)
    assert np.array_equal(w.robust_everywhere, w.robust[0] & w.robust[1])
    assert w.b_min_over_task()[0] == pytest.approx(max(w.b_min[:, 0]))
    for mi, bi in ((10.0, 3000.0), (10.0, 100.0)):
        expect = [all(loop_at(p, k).stable(mi, bi, c, k) for k in k_eqs for c in corners)
                  for p in ps]  # fmt: skip
        assert robust_at_poses(ps, loop_at, mi, bi) == expect
    doc = w.to_dict()
    assert len(doc["poses"]) == 2 and "robust_at_every_pose" in doc
    assert isinstance(Corner(0.0, 0.0), Corner)


def test_select_poses_keeps_the_order_and_names_the_valid_ones(poses):
    ps = poses[0]
    got = select_poses(ps, ["hole y=+0.15", "drive -95 mm"])
    assert [p.label for p in got] == ["hole y=+0.15", "drive -95 mm"]
    with pytest.raises(KinematicsError, match=r"unknown task pose\(s\) \['nowhere'\].*drive"):
        select_poses(ps, ["nowhere"])


@pytest.mark.parametrize(
    "args",
    [
        ["--n-m", "1"],
        ["--robot", "ur5"],
        ["--identify", "9"],
        ["--trial", "--robot", "iiwa7_physical"],
    ],
)
def test_script_rejects_bad_input(tmp_path, args):
    r = subprocess.run([sys.executable, str(SCRIPT), *args, "--out", str(tmp_path / "x")],
                       capture_output=True, text=True, cwd="/")  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_script_writes_the_map(tmp_path):
    import json

    r = subprocess.run([sys.executable, str(SCRIPT), "--n-m", "4", "--n-b", "8", "--out",
                        str(tmp_path / "w")], capture_output=True, text=True, cwd="/")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "w" / "workspace_map.json").read_text())
    assert len(doc["poses"]) == 41 and (tmp_path / "w" / "workspace_map.png").is_file()
    ctl = doc["configuration"]["controller"]  # the controller the sampled analysis used
    assert doc["configuration"]["controller_file"].endswith("controller.toml")
    assert ctl["admittance_rate_hz"] == 500.0


def test_robot_at_pose_moves_the_board_with_the_tip(robot, poses):
    """At θ_nom the robot is unchanged; elsewhere the stage moves by the tip's offset and the
    trial's start pose is 95 mm behind the pose (orientation held)."""
    import mujoco

    from cobot_drill.experiments.trial import start_configuration
    from cobot_drill.identification.poses import robot_at_pose

    ps = poses[0]
    (nom,) = [p for p in ps if not any(p.offset_m)]
    pose = select_poses(ps, ["hole y=+0.15"])[0]
    base = mujoco.mj_name2id(robot.mj_model, mujoco.mjtObj.mjOBJ_BODY, "stage_base")
    r0, r1 = robot_at_pose(robot, nom), robot_at_pose(robot, pose)
    np.testing.assert_allclose(r0.new_scene_model().body_pos[base], robot.mj_model.body_pos[base])
    np.testing.assert_allclose(r1.new_scene_model().body_pos[base] - robot.mj_model.body_pos[base],
                               pose.offset_m, atol=1e-12)  # fmt: skip
    kin = Kinematics(r1)
    _, p_start, _ = start_configuration(kin)
    p_pose, _ = Kinematics(robot).fk(pose.q, robot.tcp_site)
    np.testing.assert_allclose(p_start - p_pose, [-0.095, 0.0, 0.0], atol=1e-8)


def test_robot_at_pose_refuses_elastic_joints(poses):
    from cobot_drill.errors import ModelError
    from cobot_drill.identification.poses import robot_at_pose
    from cobot_drill.model.robots import load_named_robot

    with pytest.raises(ModelError, match=r"elastic joints.*rigid-joint robot"):
        robot_at_pose(load_named_robot("iiwa7_physical"), poses[0][0])


@pytest.mark.slow
def test_script_trial_at_the_least_favourable_pose(tmp_path):
    import json

    r = subprocess.run([sys.executable, str(SCRIPT), "--n-m", "2", "--n-b", "2", "--trial",
                        "--out", str(tmp_path / "w")], capture_output=True, text=True,
                       cwd="/")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "w" / "workspace_map.json").read_text())
    nom, worst = doc["trial"]["trials"]
    assert nom["pose"] == "drive +0 mm" and worst["pose"] != nom["pose"]
    b = doc["trial"]["pair"]["b_N_s_per_m"]
    assert nom["robust_b_min_N_s_per_m"] < b < worst["robust_b_min_N_s_per_m"]
    assert r.stdout.count("trial m = 20 kg") == 2
