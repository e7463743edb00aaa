"""The identification re-run at other poses of the task, and the task moved to a pose for a trial
there. Methods: docs/identification.md, "Other poses of the task"."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.analysis.workspace import TaskPose
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.errors import ModelError
from cobot_drill.identification.fit import max_deviation
from cobot_drill.identification.report import identify
from cobot_drill.identification.sweep import SweepConfig, SweepRig
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel


@dataclasses.dataclass(frozen=True)
class PoseIdentification:
    """T_i at pose ``label``: per joint the 2/1 fit (b1, b0, a1, a0) and the points' largest
    deviation from the configured T_i [dB, deg]."""

    label: str
    fits: dict[int, tuple[float, float, float, float]]
    max_db: dict[int, float]
    max_deg: dict[int, float]

    def to_dict(self) -> dict:
        return {"pose": self.label,
                "joints": {str(j): {"fit": list(self.fits[j]), "max_db": self.max_db[j],
                                    "max_deg": self.max_deg[j]} for j in self.fits}}  # fmt: skip


def identify_at_poses(
    robot: RobotModel, poses: Sequence[TaskPose], config: SweepConfig | None = None
) -> list[PoseIdentification]:
    """Identify the T_i at each pose (docs/identification.md)."""
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    kin = Kinematics(robot)
    out = []
    for pose in poses:
        joints = kin.moving_joints(pose.q, robot.ref_site, robot.drilling_axis)
        cfg = dataclasses.replace(config or SweepConfig(), joints=tuple(joints))
        ident = identify(robot, dyn, cfg, pose.q, rig=SweepRig(contact=False))
        fits, db, deg = {}, {}, {}
        for j, frf in ident.sweep.frf.items():
            ok = ~frf.flagged
            r = frf.H[ok] / dyn.tf(j).freqresp(frf.freqs_hz[ok])
            f = ident.fits[j]
            fits[j] = (f.b1, f.b0, f.a1, f.a0)
            db[j], deg[j] = max_deviation(r)
        out.append(PoseIdentification(pose.label, fits, db, deg))
    return out


def robot_at_pose(robot: RobotModel, pose: TaskPose) -> RobotModel:
    """``robot`` with the task moved to ``pose``: nominal pose ``pose.q``, the stage moved by
    ``pose.offset_m``; ModelError if elastic or without the stage."""
    if robot.elastic:
        raise ModelError(
            f"robot {robot.name!r} has elastic joints: its rest deflection belongs to its own "
            "nominal pose; a trial at another pose needs a rigid-joint robot (e.g. iiwa7)"
        )
    model = robot.new_scene_model()
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.BODY_STAGE_BASE)
    if base < 0:
        raise ModelError(f"robot {robot.name!r}'s scene has no {C.BODY_STAGE_BASE!r} body")
    model.body_pos[base] += np.asarray(pose.offset_m, dtype=float)
    return dataclasses.replace(robot, q_nom=np.array(pose.q, dtype=float), pristine_scene=model,
                               mj_model=copy.deepcopy(model))  # fmt: skip
