"""The MuJoCo scene as Rerun archetypes: a static mesh per visual geom, body poses T_world_body
by replaying ``qpos`` (MuJoCo quaternions wxyz, Rerun's xyzw; docs/recording.md)."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import rerun as rr

from cobot_drill.recording import meshes

APPLICATION_ID = "cobot_drill"
#: Timeline of every recording: simulated time since the start of the trial (after settling).
TIMELINE = "sim_time"
#: Floor drawn around the other geoms' extent, this much beyond it on each side [m].
FLOOR_MARGIN_M = 0.35


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion(s) ``(..., 4)`` wxyz → Rerun xyzw."""
    q = np.asarray(q)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _clean(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name)


def _texture_mean(model: mujoco.MjModel, tex: int) -> np.ndarray:
    """Mean RGB (0..1) of a texture's texels (every 7th texel: a checker's mean either way)."""
    adr, w, h, c = (
        int(x[tex]) for x in (model.tex_adr, model.tex_width, model.tex_height, model.tex_nchannel)
    )
    texels = np.asarray(model.tex_data[adr : adr + w * h * c]).reshape(-1, c)[::7, :3]
    return texels.mean(axis=0, dtype=float) / 255.0


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """A geom's colour as MuJoCo draws it (RGBA u8): its material's (times its texture's mean)
    if it has one, else its own."""
    mat = model.geom_matid[g]
    rgba = np.array(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g], dtype=float)
    if mat >= 0:
        tex = [int(t) for t in np.atleast_1d(model.mat_texid[mat]) if t >= 0]
        if tex:
            rgba[:3] *= _texture_mean(model, tex[0])
    return np.clip(np.round(rgba * 255), 0, 255).astype(np.uint8)


def geom_mesh(
    model: mujoco.MjModel, g: int, plane_half: tuple[float, float] | None = None
) -> meshes.TriMesh:
    """The triangle mesh of one geom in its own frame (a plane ``plane_half`` [m], default its
    size); ValueError for a mesh, hfield or sdf geom (the scene has none)."""
    t, s, G = mujoco.mjtGeom(int(model.geom_type[g])), model.geom_size[g], mujoco.mjtGeom
    make = {
        G.mjGEOM_BOX: lambda: meshes.box(s),
        G.mjGEOM_PLANE: lambda: meshes.quad(*(plane_half or (s[0], s[1]))),
        G.mjGEOM_SPHERE: lambda: meshes.sphere(s[0]),
        G.mjGEOM_ELLIPSOID: lambda: meshes.ellipsoid(s),
        G.mjGEOM_CYLINDER: lambda: meshes.cylinder(s[0], s[1]),
        G.mjGEOM_CAPSULE: lambda: meshes.capsule(s[0], s[1]),
    }.get(t)
    if make is not None:
        return make()
    raise ValueError(
        f"geom {model.geom(g).name!r}: type {t.name} has no mesh here "
        "(supported: box, plane, sphere, ellipsoid, cylinder, capsule)"
    )


_GEOM_MESHES: dict[tuple, rr.Mesh3D] = {}


def geom_archetype(
    model: mujoco.MjModel, g: int, rgba: np.ndarray, plane_half: tuple[float, float] | None = None
) -> rr.Mesh3D:
    """The ``Mesh3D`` of one geom in ``rgba``, cached by shape and colour (trials repeat them)."""
    key = (int(model.geom_type[g]), tuple(model.geom_size[g]), plane_half, tuple(rgba))
    arch = _GEOM_MESHES.get(key)
    if arch is None:
        if len(_GEOM_MESHES) > 512:
            _GEOM_MESHES.clear()
        arch = _GEOM_MESHES[key] = mesh_archetype(geom_mesh(model, g, plane_half), rgba)
    return arch


def mesh_archetype(mesh: meshes.TriMesh, rgba: np.ndarray) -> rr.Mesh3D:
    """A :class:`~.meshes.TriMesh` as a Rerun ``Mesh3D`` of one colour."""
    return rr.Mesh3D(
        vertex_positions=mesh.positions.astype(np.float32),
        vertex_normals=mesh.normals.astype(np.float32),
        triangle_indices=mesh.triangles.astype(np.uint32),
        albedo_factor=[int(c) for c in rgba],
    )


@dataclasses.dataclass(frozen=True)
class SceneLayout:
    """Which geoms are drawn and under which entity paths."""

    geoms: tuple[int, ...]
    bodies: tuple[int, ...]  # those carrying a drawn geom, the world body 0 excluded
    moving: tuple[int, ...]  # of ``bodies``, those not welded to the world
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
    body_paths = {b: f"{root}/{_clean(model.body(b).name or f'body_{b}')}" for b in bodies}
    geom_paths = {
        g: f"{body_paths[int(model.geom_bodyid[g])]}/{_clean(model.geom(g).name or f'geom_{g}')}"
        for g in geoms
    }
    moving = tuple(b for b in bodies if b != 0 and model.body_weldid[b] != 0)
    return SceneLayout(geoms, bodies, moving, body_paths, geom_paths)


@dataclasses.dataclass(frozen=True, eq=False)
class Replay:
    """World poses from replaying logged ``qpos`` rows (``mj_kinematics``)."""

    xpos: np.ndarray  # (N, nbody, 3) [m]
    xquat: np.ndarray  # (N, nbody, 4), MuJoCo's wxyz
    xmat: np.ndarray  # (N, nbody, 9): R_world_body row-major
    site_xpos: np.ndarray  # (N, nsite, 3) [m]


def replay_kinematics(model: mujoco.MjModel, qpos: np.ndarray) -> Replay:
    """Body and site poses for every row of ``qpos`` (``(N, nq)``), on a copy of ``model``."""
    m = copy.deepcopy(model)
    d = mujoco.MjData(m)
    names = [f.name for f in dataclasses.fields(Replay)]  # MjData's arrays of the same names
    out = {a: np.empty((qpos.shape[0], *getattr(d, a).shape)) for a in names}
    for k, row in enumerate(qpos):
        d.qpos[:] = row
        mujoco.mj_kinematics(m, d)
        for a in names:
            out[a][k] = getattr(d, a)
    return Replay(**out)


def _floor_extent(model: mujoco.MjModel, d: mujoco.MjData, layout: SceneLayout) -> np.ndarray:
    """``(2, 2)`` world x/y range [m] of the non-plane geoms at ``d``'s pose, plus the margin."""
    pts = []
    for g in layout.geoms:
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        r = float(model.geom_rbound[g])
        pts += [d.geom_xpos[g][:2] - r, d.geom_xpos[g][:2] + r]
    pts = np.array(pts)
    return np.stack([pts.min(axis=0) - FLOOR_MARGIN_M, pts.max(axis=0) + FLOOR_MARGIN_M], axis=1)


def log_scene_static(
    rec: rr.RecordingStream,
    model: mujoco.MjModel,
    layout: SceneLayout,
    qpos: np.ndarray | None = None,
    alpha: dict[int, int] | None = None,
) -> None:
    """Static meshes and poses of the drawn geoms and world-fixed bodies; planes cut to the other
    geoms' extent at ``qpos`` (default qpos0); ``alpha`` by geom id."""
    d = mujoco.MjData(copy.deepcopy(model))
    if qpos is not None:
        d.qpos[:] = qpos
    mujoco.mj_kinematics(model, d)
    for b in [b for b in layout.bodies if b not in layout.moving]:
        pose = rr.Transform3D(translation=d.xpos[b], quaternion=wxyz_to_xyzw(d.xquat[b]))
        rec.log(layout.body_paths[b], pose, static=True)
    extent = _floor_extent(model, d, layout)
    for g in layout.geoms:
        pos, quat = model.geom_pos[g].copy(), model.geom_quat[g]
        plane_half = None
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            # cut to the scene (a horizontal floor): a rectangle centred on the extent
            R_world_body = d.xmat[model.geom_bodyid[g]].reshape(3, 3)
            centre_w = np.r_[extent.mean(axis=1), d.geom_xpos[g][2]]
            pos = pos + R_world_body.T @ (centre_w - d.geom_xpos[g])
            plane_half = tuple((extent[:, 1] - extent[:, 0]) / 2)
        rgba = geom_rgba(model, g)
        if alpha and g in alpha:
            rgba[3] = alpha[g]
        pose = rr.Transform3D(translation=pos, quaternion=wxyz_to_xyzw(quat))
        rec.log(layout.geom_paths[g], pose, geom_archetype(model, g, rgba, plane_half), static=True)


def open_recording(path, recording_id: str, blueprint) -> rr.RecordingStream:
    """A recording saved to ``path`` with ``blueprint``, on sim time only (no wall clock, tick)."""
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    rec.save(path, default_blueprint=blueprint)
    return rec


def send_series(rec: rr.RecordingStream, path: str, lines: rr.SeriesLines, times, scalars) -> None:
    """A plot's static style ``lines`` and its ``scalars`` (``rr.Scalars.columns``) at ``times``."""
    rec.log(path, lines, static=True)
    rec.send_columns(path, indexes=[times], columns=scalars)


def time_column(times_ns) -> rr.TimeColumn:
    """Times ``times_ns`` [ns] as a duration column on :data:`TIMELINE`."""
    return rr.TimeColumn(TIMELINE, duration=np.asarray(times_ns).astype("timedelta64[ns]"))


def send_body_poses(
    rec: rr.RecordingStream, layout: SceneLayout, replay: Replay, times_ns: np.ndarray
) -> None:
    """Poses of the moving bodies at ``times_ns`` [ns] (one row at the first if it did not move)."""
    all_rows, first_row = time_column(times_ns), time_column(times_ns[:1])
    xpos = np.ascontiguousarray(replay.xpos.transpose(1, 0, 2))  # (nbody, N, 3)
    xquat = np.ascontiguousarray(replay.xquat.transpose(1, 0, 2))
    for b in layout.moving:
        times = all_rows
        xp, xq = xpos[b], xquat[b]
        if (xp == xp[0]).all() and (xq == xq[0]).all():
            times = first_row
            xp, xq = xp[:1], xq[:1]
        poses = rr.Transform3D.columns(translation=xp, quaternion=wxyz_to_xyzw(xq))
        rec.send_columns(layout.body_paths[b], indexes=[times], columns=poses)
