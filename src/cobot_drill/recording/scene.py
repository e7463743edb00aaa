"""The MuJoCo scene as Rerun archetypes: shapes from the model, body poses by replaying ``qpos``.

Every visual geom (the geom groups MuJoCo renders by default, ``MjvOption().geomgroup``) becomes
one entity ``/world/<body>/<geom>`` whose shape (type, size, rgba) is read from the ``MjModel`` and
logged static, with the geom's pose in its body frame (``geom_pos``, ``geom_quat``) as a static
``Transform3D``. Each body that carries a visual geom is an entity ``/world/<body>`` holding the
body's world pose (``T_world_body``): static for bodies welded to the world, over time for the
others, computed by ``mj_kinematics`` on a copy of the model from the logged ``qpos``. Bodies are
siblings under ``/world`` (their poses are world poses), geoms are children of their body.

Rerun's primitives are centred at the origin along z, as MuJoCo's, except capsules, which Rerun
draws from (0,0,0) to (0,0,length): they are shifted by −half length. Planes are drawn as thin
boxes. MuJoCo quaternions are wxyz, Rerun's xyzw.
"""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import rerun as rr

#: Thickness drawn for MuJoCo planes [m].
PLANE_THICKNESS_M = 0.001


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion(s) ``(..., 4)`` wxyz → Rerun xyzw."""
    q = np.asarray(q)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _clean(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name)


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """A geom's colour as MuJoCo draws it (RGBA u8): its material's rgba if any, else its own."""
    mat = model.geom_matid[g]
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
    return np.clip(np.round(np.asarray(rgba) * 255), 0, 255).astype(np.uint8)


def geom_archetype(model: mujoco.MjModel, g: int) -> tuple[object, np.ndarray]:
    """``(archetype, local_offset)`` of one geom in its own frame.

    ``local_offset`` [m] is the extra translation along the geom's z (capsules: −half length).

    Raises:
        ValueError: for geom types without a primitive here (mesh, hfield, sdf); the scene has none.
    """
    t = mujoco.mjtGeom(int(model.geom_type[g]))
    s = model.geom_size[g]
    c = [geom_rgba(model, g)]
    zero = np.zeros(3)
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[s], colors=c, fill_mode="solid"), zero
    if t == mujoco.mjtGeom.mjGEOM_PLANE:
        return rr.Boxes3D(
            half_sizes=[[s[0], s[1], PLANE_THICKNESS_M / 2]],
            centers=[[0, 0, -PLANE_THICKNESS_M / 2]],
            colors=c,
            fill_mode="solid",
        ), zero
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[s[0]] * 3], colors=c, fill_mode="solid"), zero
    if t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[s], colors=c, fill_mode="solid"), zero
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], colors=c, fill_mode="solid"), zero
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]], colors=c), np.array([0, 0, -s[1]])
    raise ValueError(
        f"geom {model.geom(g).name!r}: type {t.name} has no Rerun primitive here "
        "(supported: box, plane, sphere, ellipsoid, cylinder, capsule)"
    )


@dataclasses.dataclass(frozen=True)
class SceneLayout:
    """Which geoms are drawn and under which entity paths.

    Attributes:
        geoms: geom ids drawn.
        bodies: body ids that carry a drawn geom (world body 0 excluded: its geoms are static).
        moving: the subset of ``bodies`` not welded to the world (posed over time).
        body_paths: entity path of each body in ``bodies``.
        geom_paths: entity path of each geom in ``geoms``.
    """

    geoms: tuple[int, ...]
    bodies: tuple[int, ...]
    moving: tuple[int, ...]
    body_paths: dict[int, str]
    geom_paths: dict[int, str]


def scene_layout(model: mujoco.MjModel, root: str = "/world") -> SceneLayout:
    """The visual geoms (default-visible groups of ``model.vis``) and their entity paths."""
    opt = mujoco.MjvOption()  # MuJoCo's default visibility flags per geom group
    geoms = tuple(
        g
        for g in range(model.ngeom)
        if opt.geomgroup[min(int(model.geom_group[g]), len(opt.geomgroup) - 1)]
        and model.geom_rgba[g][3] > 0
    )
    bodies = tuple(sorted({int(model.geom_bodyid[g]) for g in geoms}))
    body_paths = {}
    for b in bodies:
        name = model.body(b).name or f"body_{b}"
        body_paths[b] = f"{root}/{_clean(name)}"
    geom_paths = {}
    for g in geoms:
        name = model.geom(g).name or f"geom_{g}"
        geom_paths[g] = f"{body_paths[int(model.geom_bodyid[g])]}/{_clean(name)}"
    moving = tuple(b for b in bodies if b != 0 and model.body_weldid[b] != 0)
    return SceneLayout(geoms, bodies, moving, body_paths, geom_paths)


@dataclasses.dataclass(frozen=True, eq=False)
class Replay:
    """World poses from replaying logged ``qpos`` rows (``mj_kinematics``).

    Attributes:
        xpos: ``(N, nbody, 3)`` body positions [m].
        xquat: ``(N, nbody, 4)`` body orientations (MuJoCo wxyz).
        site_xpos: ``(N, nsite, 3)`` site positions [m].
    """

    xpos: np.ndarray
    xquat: np.ndarray
    site_xpos: np.ndarray


def replay_kinematics(model: mujoco.MjModel, qpos: np.ndarray) -> Replay:
    """Body and site poses for every row of ``qpos`` (``(N, nq)``), on a copy of ``model``."""
    m = copy.deepcopy(model)
    d = mujoco.MjData(m)
    n = qpos.shape[0]
    xpos = np.empty((n, m.nbody, 3))
    xquat = np.empty((n, m.nbody, 4))
    site = np.empty((n, m.nsite, 3))
    for k in range(n):
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(m, d)
        xpos[k] = d.xpos
        xquat[k] = d.xquat
        site[k] = d.site_xpos
    return Replay(xpos, xquat, site)


def log_scene_static(rec: rr.RecordingStream, model: mujoco.MjModel, layout: SceneLayout) -> None:
    """Shapes and in-body poses of all drawn geoms, and the poses of world-fixed bodies (static)."""
    d = mujoco.MjData(copy.deepcopy(model))
    mujoco.mj_kinematics(model, d)
    for b in layout.bodies:
        if b not in layout.moving:
            rec.log(
                layout.body_paths[b],
                rr.Transform3D(translation=d.xpos[b], quaternion=wxyz_to_xyzw(d.xquat[b])),
                static=True,
            )
    for g in layout.geoms:
        arch, offset = geom_archetype(model, g)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        rec.log(
            layout.geom_paths[g],
            rr.Transform3D(
                translation=model.geom_pos[g] + R.reshape(3, 3) @ offset,
                quaternion=wxyz_to_xyzw(model.geom_quat[g]),
            ),
            arch,
            static=True,
        )


def send_body_poses(
    rec: rr.RecordingStream,
    layout: SceneLayout,
    replay: Replay,
    times_ns: np.ndarray,
    timeline: str = "sim_time",
) -> None:
    """Poses of the moving bodies as columns on ``timeline`` at ``times_ns`` [ns] (one row per
    ``qpos`` row).

    A body that did not move during the replay (the stage parked at its hole, idle cutting faces)
    gets one row at the first time instead of a column of equal rows.
    """
    all_rows = rr.TimeColumn(timeline, duration=np.asarray(times_ns).astype("timedelta64[ns]"))
    first_row = rr.TimeColumn(timeline, duration=np.asarray(times_ns[:1]).astype("timedelta64[ns]"))
    for b in layout.moving:
        times = all_rows
        xp, xq = replay.xpos[:, b], replay.xquat[:, b]
        if np.array_equal(xp.min(axis=0), xp.max(axis=0)) and np.array_equal(
            xq.min(axis=0), xq.max(axis=0)
        ):
            times = first_row
            xp, xq = xp[:1], xq[:1]
        rec.send_columns(
            layout.body_paths[b],
            indexes=[times],
            columns=rr.Transform3D.columns(translation=xp, quaternion=wxyz_to_xyzw(xq)),
        )
