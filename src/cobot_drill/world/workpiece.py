"""The drillable strand board on its stage: a cutting face per hole on a spring k_e, and the
cutting law d(depth)/dt = (cut_rate / ρ) max(0, F - ρ thrust_threshold) (docs/workpiece.md)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.config import check_params, from_table, param
from cobot_drill.errors import ConfigError
from cobot_drill.model.robot import name_id
from cobot_drill.run.converters import material_table
from cobot_drill.world.excitation import DensityProfile

#: The softest workpiece [N/m] (a 20 N push would compress it 0.2 m; k_e = 0 is no board).
MIN_K_E_N_PER_M = 100.0


@dataclasses.dataclass(frozen=True)
class Material:
    """Workpiece material (keys and sources: docs/workpiece.md, "Materials"); ConfigError."""

    name: str  # required: records name what was drilled
    k_e: float = param(16599.0, lo=MIN_K_E_N_PER_M, hi=1e6, unit="N/m")
    b_e: float = param(0.0, lo=0.0, hi=1e4, unit="N*s/m")
    cut_rate: float = param(6.8e-5, lo=0.0, hi=1e-2, unit="m/(N*s)")
    thrust_threshold: float = param(8.0, lo=0.0, hi=1e3, unit="N")
    thickness: float = param(0.010, lo=0.001, hi=0.1, unit="m")
    #: standard deviation of the relative density along a hole (0: a uniform board) [-]
    density_std: float = param(0.0, lo=0.0, hi=0.5)
    #: correlation length of the density variation along the depth [m]
    density_corr_length_m: float = param(6e-4, lo=2e-4, hi=0.01, unit="m")

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(
                f"Material.name = {self.name!r}: a material needs a name (e.g. 'strand_board')"
            )
        check_params(self)


def load_material(name: str = "strand_board", path: str = "materials") -> Material:
    """A material of ``path``, ``FILE:name`` or ``FILE`` (one material), every key of
    :class:`Material` given (none from a default); ConfigError naming what is wrong (an unknown
    material lists the valid ones). docs/workpiece.md, "Materials"."""
    name, table, src = material_table(name, path)
    return from_table(Material, {"name": name, **table}, source=src, section=name, complete=True)


#: The stage clamped [N/m], [N*s/m]: an assumption (5 µm/N along the rail; damping ratio about
#: 0.7 with the carriage and board, 2.7 kg).
STAGE_CLAMP_N_PER_M, STAGE_CLAMP_N_S_PER_M = 2e5, 1000.0


class Workpiece:
    """Runtime state of the board: per-hole depths, the active hole and the stage target (sets
    the cutting faces' joint stiffness and damping in ``model``)."""

    def __init__(self, model: mujoco.MjModel, material: Material):
        self.model = model
        self.material = material
        # The hole locations are the cutting faces of the scene MJCF (hole_0_face, hole_1_face, ..).
        faces = []
        while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.hole_face_body(len(faces))) >= 0:
            faces.append(model.body(C.hole_face_body(len(faces))).id)
        if not faces:
            raise ConfigError(f"the scene has no cutting faces ({C.hole_face_body(0)}, ...)")
        self.n_holes = len(faces)
        #: body ids of the cutting faces (the spindle ripple acts on the active one)
        self.face_bodies = tuple(faces)
        #: y of each hole in the board's frame [m] (the faces' body positions).
        self.hole_y = tuple(float(model.body_pos[b][1]) for b in faces)
        JOINT, GEOM = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM
        joints = [name_id(model, JOINT, C.hole_face_joint(i), "joint") for i in range(self.n_holes)]
        self.qadr = model.jnt_qposadr[joints].copy()
        self._qadr = [int(a) for a in self.qadr]
        self.dadr = model.jnt_dofadr[joints].copy()
        self.geoms = np.array(
            [name_id(model, GEOM, C.hole_face_geom(i), "geom") for i in range(self.n_holes)]
        )
        self.stage_qadr = model.jnt_qposadr[name_id(model, JOINT, C.JOINT_STAGE, "joint")]
        self.stage_act = name_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, C.ACTUATOR_STAGE, "actuator")
        self.stage_dadr = int(model.jnt_dofadr[model.actuator_trnid[self.stage_act, 0]])
        #: the stage's own servo (kp [N/m], damping [N*s/m]), restored by clamp_stage(False)
        self._stage_servo = (float(model.actuator_gainprm[self.stage_act, 0]),
                             float(model.dof_damping[self.stage_dadr]))  # fmt: skip
        self.bit_geom = name_id(model, GEOM, C.GEOM_BIT_TIP, "geom")
        model.jnt_stiffness[joints] = material.k_e
        model.dof_damping[self.dadr] = material.b_e
        self.depth = np.zeros(self.n_holes)
        self.active = 0
        self.broke_through = np.zeros(self.n_holes, dtype=bool)
        self.thrust = 0.0
        self.density = DensityProfile.uniform(material.thickness)
        self._data: mujoco.MjData | None = None  # the MjData of the last step, and its qpos
        self._qpos: np.ndarray | None = None
        self._f6 = np.zeros(6)  # a contact's force, written by mj_contactForce
        self.reset_board()

    def set_density(self, profile: DensityProfile) -> None:
        """The relative density along the active hole from now on (a trial draws one per hole,
        :meth:`cobot_drill.world.excitation.DensityProfile.draw`)."""
        self.density = profile

    def reset_board(self) -> None:
        """A fresh board: every hole at depth 0."""
        self.depth[:] = 0.0
        self.model.qpos_spring[self.qadr] = 0.0
        self.broke_through[:] = False

    def stage_target(self, hole: int) -> float:
        """Stage position [m] that puts ``hole`` in front of the bit (board y = -stage y)."""
        if not 0 <= hole < self.n_holes:
            raise ConfigError(f"hole index {hole} outside 0..{self.n_holes - 1}")
        return -self.hole_y[hole]

    def select_hole(self, data: mujoco.MjData, hole: int, *, teleport: bool = False) -> None:
        """Command the stage to the hole (``teleport`` also places it there at once)."""
        y = self.stage_target(hole)
        self.active = hole
        data.ctrl[self.stage_act] = y
        if teleport:
            data.qpos[self.stage_qadr] = y
            data.qvel[self.stage_dadr] = 0.0

    def clamp_stage(self, on: bool) -> None:
        """The stage's servo stiff (``on``: a clamped stage, :data:`STAGE_CLAMP_N_PER_M`, for a
        turned board whose thrust has a component along the rail) or as the scene has it."""
        m, a = self.model, self.stage_act
        kp, damping = (STAGE_CLAMP_N_PER_M, STAGE_CLAMP_N_S_PER_M) if on else self._stage_servo
        m.actuator_gainprm[a, 0], m.actuator_biasprm[a, 1] = kp, -kp
        m.dof_damping[self.stage_dadr] = damping

    def rest_faces(self, data: mujoco.MjData) -> None:
        """Every cutting face at rest at its spring's reference (its hole's depth): undamped
        (b_e = 0), a drilled face left elsewhere rings for the whole trial."""
        data.qpos[self.qadr] = self.model.qpos_spring[self.qadr]
        data.qvel[self.dadr] = 0.0

    def face_x(self, data: mujoco.MjData) -> float:
        """Displacement of the active hole's cutting face from the board's front face [m]."""
        return float(data.qpos[self.qadr[self.active]])

    def step(self, data: mujoco.MjData, dt: float) -> float:
        """Advance the cutting law of the active hole by ``dt`` [s]; returns its depth [m]."""
        h = self.active
        mat = self.material
        qa = self._qadr[h]
        depth = self.depth.item(h)
        if data is not self._data:  # MjData.qpos makes a new array object per access: once
            self._data, self._qpos = data, data.qpos
        thrust = mat.k_e * (self._qpos.item(qa) - depth)
        self.thrust = thrust = thrust if thrust > 0.0 else 0.0
        if thrust > 0.0 and not self.broke_through[h]:
            rho = self.density.at(depth)
            excess = thrust - rho * mat.thrust_threshold
            if excess > 0.0:
                d = depth + mat.cut_rate / rho * excess * dt
                if d >= mat.thickness:
                    d = mat.thickness
                    self.broke_through[h] = True
                self.depth[h] = depth = d
                self.model.qpos_spring[qa] = d
        return depth

    def contact_force(self, data: mujoco.MjData) -> float:
        """Normal force between the bit tip and the active cutting face [N] (>= 0)."""
        if data.ncon == 0:
            return 0.0
        total = 0.0
        f = self._f6
        g, bit = int(self.geoms[self.active]), self.bit_geom
        # the contacts' geom pairs in two calls, not one contact object per contact
        con = data.contact
        for i, (g1, g2) in enumerate(zip(con.geom1.tolist(), con.geom2.tolist(), strict=True)):
            if (g1 == g and g2 == bit) or (g2 == g and g1 == bit):
                mujoco.mj_contactForce(self.model, data, i, f)
                total += f[0]
        return total
