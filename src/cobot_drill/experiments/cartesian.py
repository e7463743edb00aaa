"""Cartesian contact episodes: the admittance along one direction u (the orthogonal plane held,
``ControllerSpec.along``), a stiff face along u (a light face on a spring k_e, as the drilling
board's cutting faces), the hand isotropic (m_h, b_h, k_h on every axis); decided as the one-axis
episodes (:mod:`.episodes`). Methods and assumptions: docs/episodes.md, "Cartesian episodes".
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.spec import ControllerSpec, frame_along
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.episodes import (
    BatchEpisodeSim,
    EpisodeResult,
    EpisodeSettings,
    EpisodeSpec,
    _Variant,
    run_cached,
    run_episodes,
)
from cobot_drill.loop.world_blocks import BoardContact, PassiveHand3
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import (
    load_named_robot,
    load_robot_spec,
    mjcf_scene_spec,
    model_differences,
)
from cobot_drill.run.backends import Backend, Progress
from cobot_drill.world.human import set_hand_mass
from cobot_drill.world.workpiece import Material, Workpiece

#: The face added to the scene (its body, slide joint and geom).
FACE_BODY, FACE_JOINT, FACE_GEOM = "cartesian_face", "cartesian_face_u", "cartesian_face_geom"
#: As the board's cutting faces (drilling_scene.xml): 0.1 kg, 2 mm thick, a 1 ms contact.
FACE_MASS_KG = 0.1
FACE_HALF_SIZE_M = (0.001, 0.006, 0.006)
FACE_SOLREF = (0.001, 1.0)
#: The bit's tip geom (its sphere touches the face).
BIT_TIP_GEOM = "bit_tip_geom"


def face_scene(robot: RobotModel, direction: Sequence[float]) -> tuple[mujoco.MjModel, float]:
    """``robot``'s scene with a face on a slide joint along the unit ``direction`` touching the
    tip at θ_nom (not the board's faces), the hand at the tip (as the MIMO analysis has it); and
    the tip's position along the direction [m] (where contact begins)."""
    u = np.asarray(direction, dtype=float)
    spec = mjcf_scene_spec(load_robot_spec(robot.name))[0]  # the loader's scene spec
    plain = spec.compile()
    diff = model_differences(plain, robot.mj_model)
    if diff:
        raise ConfigError(f"{robot.name}: the robot differs from its definition's scene in "
                          f"{', '.join(diff[:4])} (an edited robot has no face scene)")  # fmt: skip
    d = mujoco.MjData(plain)
    robot.place(d, robot.q_nom)
    mujoco.mj_forward(plain, d)
    g = plain.geom(BIT_TIP_GEOM).id
    s = d.geom_xpos[g] + plain.geom_size[g][0] * u  # the sphere's front along u
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.array(frame_along(u)).T.ravel())  # columns: u, t, u × t
    body = spec.worldbody.add_body(name=FACE_BODY, pos=s, quat=quat, gravcomp=1.0)
    body.explicitinertial = True
    body.mass = FACE_MASS_KG
    body.ipos = [FACE_HALF_SIZE_M[0], 0.0, 0.0]
    body.inertia = [4e-6, 4e-6, 4e-6]
    body.add_joint(name=FACE_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    body.add_geom(name=FACE_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(FACE_HALF_SIZE_M),
                  pos=[FACE_HALF_SIZE_M[0], 0.0, 0.0], contype=0, conaffinity=2, condim=1,
                  solref=list(FACE_SOLREF), group=2)  # fmt: skip
    model = spec.compile()
    wp = Workpiece(model, Material(name="cartesian"))
    model.geom_conaffinity[wp.geoms] = 0  # the board's own faces are out of the way
    model.geom_contype[wp.geoms] = 0
    # the hand body (its mass, and where the hands' wrench acts) moved from the handle to the tip
    hand = plain.body(C.BODY_HAND).id
    parent = int(plain.body_parentid[hand])
    p_tip = d.site_xpos[plain.site(robot.tcp_site).id]
    R_parent = d.xmat[parent].reshape(3, 3)
    model.body_pos[hand] = R_parent.T @ (p_tip - d.xpos[parent])
    return model, float(p_tip @ u)


def along(spec: ControllerSpec, u: Sequence[float], all_axes: bool = False) -> ControllerSpec:
    """``spec`` admittance-controlled along ``u`` only (``ControllerSpec.along``), or along
    every axis of that frame (``all_axes``)."""
    out = spec.along(u)
    return dataclasses.replace(out, axis_modes=("admittance",) * 3) if all_axes else out


class _FaceVariant(_Variant):
    """The face scene for one (m_h, k_e): the hand's mass, the face's spring k_e [N/m]."""

    def __init__(self, base: mujoco.MjModel, m_h: float, k_e: float):
        self.model = model = copy.deepcopy(base)
        self.workpiece = Workpiece(model, Material(name="cartesian"))
        j = model.joint(FACE_JOINT).id
        model.jnt_stiffness[j] = k_e
        self.face_qadr = int(model.jnt_qposadr[j])
        set_hand_mass(model, model.body(C.BODY_HAND).id, m_h)


class CartesianEpisodeSim(BatchEpisodeSim):
    """:class:`~.episodes.BatchEpisodeSim` along the unit ``direction`` (base frame): the
    controller admittance-controlled along it only (``all_axes``: along every axis of the frame,
    M = m I, B = b I), the face and the hands' feed along it."""

    def __init__(
        self,
        robot: RobotModel,
        direction: Sequence[float],
        nthread: int = 0,
        all_axes: bool = False,
    ):
        self.all_axes = bool(all_axes)
        u = np.asarray(direction, dtype=float)
        if u.shape != (3,) or not abs(np.linalg.norm(u) - 1.0) < 1e-9:
            raise ConfigError(f"direction {direction!r} must be a unit 3-vector")
        self.u = u
        self._base, self.s_surface = face_scene(robot, u)
        super().__init__(robot, nthread)

    def new_variant(self, m_h: float, k_e: float) -> _Variant:
        if not k_e > 0:
            raise ConfigError("a Cartesian episode needs a face: k_e > 0")
        return _FaceVariant(self._base, m_h, k_e)

    def controller_spec(self, st: EpisodeSettings) -> ControllerSpec:
        assert st.controller is not None
        return along(st.controller, self.u, self.all_axes)

    def world(self, v, data, specs, st, spec_c) -> tuple[PassiveHand3, BoardContact]:
        """The isotropic hands feeding along u and the face's contact."""
        k_e = np.array([s.k_e for s in specs])
        hand = PassiveHand3(
            v.model, [s.m_h for s in specs], [s.b_h for s in specs], [s.k_h for s in specs],
            np.full(len(specs), st.preload_N), st.preload_ramp_s, st.pulse_N, st.pulse_at_s,
            st.pulse_s, self.u, spec_c.dt_s, spec_c.jpc_dt_s,
        )  # fmt: skip
        return hand, BoardContact(self.s_surface, v.face_qadr, k_e)


def run_cartesian_chunk(
    chunk: tuple[str, tuple[float, float, float], tuple[EpisodeSpec, ...], EpisodeSettings],
    threads: int,
) -> list[EpisodeResult]:
    """A runner task: ``(robot name, direction, all_axes, specs, settings)`` on this process."""
    robot_name, u, all_axes, specs, settings = chunk
    key = ("cartesian", robot_name, tuple(u), bool(all_axes), int(threads))
    return run_cached(key, lambda: CartesianEpisodeSim(load_named_robot(robot_name), u, threads,
                                                       all_axes), specs, settings)  # fmt: skip


def run_cartesian_episodes(
    specs: Sequence[EpisodeSpec],
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    chunk_size: int = 160,
    robot: str = DEFAULT_ROBOT,
    progress: Progress | None = None,
    *,
    direction: Sequence[float],
    all_axes: bool = False,
) -> list[EpisodeResult]:
    """:func:`~.episodes.run_episodes` along the unit ``direction`` (``all_axes``: admittance on
    every axis)."""
    head = (tuple(float(x) for x in direction), bool(all_axes))
    return run_episodes(specs, settings, backend, chunk_size, robot, progress,
                        task=run_cartesian_chunk, head=head)  # fmt: skip
