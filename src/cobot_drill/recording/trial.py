"""Record one drilling trial into an ``.rrd`` file (headless): 3D scene, signals, the AR display
and events on the log's ``sim_time`` timeline (entities and time: docs/recording.md)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from cobot_drill import constants as C
from cobot_drill.experiments.trial import TrialOutcome, TrialPhase
from cobot_drill.loop.events import EventKind
from cobot_drill.recording import hud, meshes, scene
from cobot_drill.recording.blueprint import TIMELINE, closeup_eye, scene_eye, trial_blueprint
from cobot_drill.recording.palette import JOINT_COLORS, PHASE_COLORS, SIGNAL_COLORS, lighter
from cobot_drill.recording.scene import send_series, time_column
from cobot_drill.recording.stage import stage_slide

#: Force arrows in the 3D view: length per newton [m/N].
FORCE_ARROW_M_PER_N = 0.005
FORCE_ARROW_RADIUS_M = 0.005
#: Rate of the arrows' and the HUD's text labels [Hz] (the values they show are sampled).
LABEL_RATE_HZ = 50.0
#: Rate of the 3D scene's poses, holes and arrows [Hz] (every k-th log row; the viewer draws at
#: most 60 frames per second). Plots and the HUD's bars have every row.
SCENE_RATE_HZ = 100.0
#: Where each force arrow starts, from its point of application [m, world]: towards the default
#: cameras (−y), so that the arrows are not hidden inside the tool.
ARROW_OFFSET_M: dict[str, np.ndarray] = {
    "F_int": np.array([0.0, -0.09, 0.03]),
    "F_h": np.array([0.0, -0.09, -0.02]),
    "F_contact": np.array([0.0, -0.05, -0.03]),
}
#: The force arrows' labels, one column above the arrows' starts at their mean x, y:
LABEL_ROW_M = 0.07  # rows apart [m] (about 1.3 text heights at the default camera)
LABEL_ABOVE_M = 0.05  # the lowest row above the highest start [m]
LABEL_ORDER = ("F_int", "F_h", "F_contact")  # top to bottom, each in its arrow's colour
LABEL_POINT_RADIUS_M = 0.002  # the dot that carries each label [m]
#: Opacity of the board (0..255) so that the holes inside it show.
BOARD_ALPHA = 150
HOLE_COLOR = (45, 25, 12, 255)

#: Signal plots: group → (scale to the plotted unit, unit, signals).
PLOTS: dict[str, tuple[float, str, tuple[str, ...]]] = {
    "force": (1.0, "N", ("F_int", "F_h", "F_contact")),
    "velocity": (1e3, "mm/s", ("v", "v_ref")),
    "depth": (1e3, "mm", ("depth", "display_depth", "tip_depth")),
    "distance": (1e3, "mm", ("distance",)),
    "effort": (1.0, "J", ("E_h",)),
}
#: Width of the phase bands under the plots' data [UI points].
PHASE_BAND_WIDTH = 7.0

_C45 = float(np.cos(np.pi / 4))
_Z_TO_X = np.array([_C45, 0.0, _C45, 0.0])  # wxyz: rotates a cylinder's z axis onto x


@dataclasses.dataclass(frozen=True)
class TrialScene:
    """What a recording needs from the trial besides its log (read right after ``trial.run``)."""

    model: mujoco.MjModel  # the trial's (its shapes; the hand mass changes at run time)
    thickness: float  # the board's [m]
    hole_depths: tuple[float, ...] = ()  # every hole's at the end [m]; (): only the trial's drawn
    stage_from_m: float | None = None  # the stage before the settle [m]; None: no slide shown

    @classmethod
    def of(cls, trial, stage_from_m: float | None = None) -> TrialScene:
        """From a :class:`cobot_drill.experiments.trial.DrillingTrial` after its run."""
        wp = trial.workpiece
        depths = tuple(float(d) for d in wp.depth)
        return cls(trial.model, float(wp.material.thickness), depths, stage_from_m)


#: The sites the force arrows start beside: F_int's sensor, the handle, the bit tip.
ARROW_SITES: dict[str, str] = {"F_int": C.SITE_FT_INT, "F_h": C.SITE_FT_H, "F_contact": C.SITE_TCP}
#: The arrows' sign along d (the contact force: the board's push on the bit, against d).
ARROW_SIGN: dict[str, float] = {"F_int": 1.0, "F_h": 1.0, "F_contact": -1.0}


def guided(outcome: TrialOutcome) -> bool:
    """The guide task (its three task axes logged): not a paper's task with free axes of its own."""
    geo = outcome.geometry
    return geo is not None and geo.guided


def force_vectors(outcome: TrialOutcome, name: str) -> np.ndarray:
    """The force ``name`` (of :data:`ARROW_SIGN`) per log row in the base frame [N] (N, 3): from
    every task axis in the guide task, else along d."""
    log, geo = outcome.log, outcome.geometry
    if _on_task_axes(outcome, name):
        return log.axes[f"{name}_axes"] @ geo.frame
    d = np.array([1.0, 0.0, 0.0]) if geo is None else geo.direction
    return np.outer(ARROW_SIGN[name] * np.asarray(log[name], dtype=float), d)


def force_magnitudes(outcome: TrialOutcome, name: str) -> np.ndarray:
    """The force ``name`` per log row [N] (N,): along d, or its magnitude over the task axes."""
    if _on_task_axes(outcome, name):
        return np.linalg.norm(outcome.log.axes[f"{name}_axes"], axis=1)
    return np.asarray(outcome.log[name], dtype=float)


def _on_task_axes(outcome: TrialOutcome, name: str) -> bool:
    """The force ``name`` logged along every task axis (the guide task)."""
    return guided(outcome) and f"{name}_axes" in outcome.log.axes


def time_ns(n: int, rate_hz: float) -> np.ndarray:
    """Sim time of rows ``0..n-1`` at ``rate_hz`` [ns] (int64, from the step index)."""
    return np.round(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


def _phase_runs(phase: np.ndarray) -> list[tuple[int, int, str]]:
    """``(first row, last row (the next run's first, or the end), phase name)`` per run."""
    phase = np.asarray(phase).astype(int)
    starts = np.r_[0, np.flatnonzero(np.diff(phase)) + 1]
    ends = np.r_[starts[1:], len(phase) - 1]
    return [
        (int(a), int(b), TrialPhase(int(phase[a])).name.lower())
        for a, b in zip(starts, ends, strict=True)
    ]


def _log_plots(
    rec: rr.RecordingStream, outcome: TrialOutcome, times: rr.TimeColumn, t_ns: np.ndarray
) -> None:
    log = outcome.log
    runs = _phase_runs(log["phase"])

    def plot(path: str, colors, names, at: rr.TimeColumn, values: np.ndarray, **style) -> None:
        """One plot's series: ``values`` (N,) or, for k lines, (N, k)."""
        scalars = rr.Scalars.columns(scalars=values.ravel())
        if values.ndim == 2:
            scalars = scalars.partition(np.full(len(values), values.shape[1]))
        send_series(rec, path, rr.SeriesLines(colors=colors, names=names, **style), at, scalars)

    for group, (scale, unit, signals) in PLOTS.items():
        path = f"/plots/{group}"
        plotted = [np.asarray(log[name], dtype=np.float64) * scale for name in signals]
        for name, values in zip(signals, plotted, strict=True):
            plot(f"{path}/{name}", [SIGNAL_COLORS[name]], [f"{name} [{unit}]"], times, values)
        if group == "depth":  # the operator's target, for reading the depth against it
            plotted.append(np.full(2, outcome.target_depth * scale))
            colors, ends = [SIGNAL_COLORS["target_depth"]], time_column(t_ns[[0, -1]])
            plot(f"{path}/target", colors, [f"target [{unit}]"], ends, plotted[-1], widths=[1.0])
        lo = min(float(np.min(v)) for v in plotted)
        hi = max(float(np.max(v)) for v in plotted)
        band = np.full(2, lo - 0.07 * max(hi - lo, 1e-9))  # the phases' bands under the data
        for i, (a, b, phase) in enumerate(runs):
            colors, at = [PHASE_COLORS.get(phase, (150, 150, 150))], time_column(t_ns[[a, b]])
            plot(f"{path}/phases/{i}_{phase}", colors, [phase], at, band, widths=[PHASE_BAND_WIDTH])
    if guided(outcome):  # the guide task: across d (task axes 1, 2)
        geo = outcome.geometry
        offset = geo.lateral(log.axes["x_axes"] @ geo.frame)  # the tip off the hole's axis [m]
        lateral = (
            ("lateral_force", 1.0, "N", log.axes["F_h_axes"][:, 1:], SIGNAL_COLORS["F_h"]),
            ("lateral_offset", 1e3, "mm", offset, SIGNAL_COLORS["distance"]),
        )
        for group, scale, unit, values, color in lateral:
            for a, name in enumerate(("along the board", "up")):
                colors, names = [lighter(color, 0.5 * a)], [f"{name} [{unit}]"]
                plot(f"/plots/{group}/{a}", colors, names, times, scale * values[:, a])
    for i, joint in enumerate(C.ARM_JOINTS):  # joint i's (reference, measured)
        c, values = JOINT_COLORS[i], np.column_stack([log.q_ref[:, i], log.q[:, i]])
        names = [f"{joint} q_ref [rad]", f"{joint} q [rad]"]
        plot(
            f"/plots/joints/{joint}", [lighter(c, 0.55), c], names, times, values, widths=[3.5, 1.5]
        )
    names = [f"{j} q − q_ref [mrad]" for j in C.ARM_JOINTS]
    plot("/plots/joint_error", list(JOINT_COLORS), names, times, (log.q - log.q_ref) * 1e3)


def scene_rows(n: int, rate_hz: float) -> np.ndarray:
    """Log rows of the 3D scene: every ``rate_hz / SCENE_RATE_HZ``-th of ``n``, and the last."""
    every = max(1, round(rate_hz / SCENE_RATE_HZ))
    return np.unique(np.r_[np.arange(0, n, every), n - 1])


def _stage_preroll(sc: TrialScene, outcome: TrialOutcome, every: int) -> tuple[np.ndarray, ...]:
    """Every ``every``-th ``qpos`` row of the stage's slide before the trial and its time [ns]."""
    moved = [e for e in outcome.log.events if e.kind is EventKind.STAGE_MOVED]
    if sc.stage_from_m is None or not moved:
        return np.empty((0, outcome.log.qpos.shape[1])), np.empty(0, dtype=np.int64)
    m, q0 = sc.model, outcome.log.qpos[0]
    qadr = int(m.jnt_qposadr[m.joint(C.JOINT_STAGE).id])
    duration = float(moved[0].data["duration_s"])
    y = stage_slide(m, sc.stage_from_m, float(q0[qadr]), duration, outcome.rate_hz)
    rows = np.tile(q0, (len(y), 1))
    rows[:, qadr] = y
    t = time_ns(len(y) + 1, outcome.rate_hz)
    return rows[::every], (t[:-1] - t[-1])[::every]


def cutaway_paths(board_path: str) -> dict[str, str]:
    """Entities only in the close-up (``cutaway``) or only in the scene (``board``, ``holes``)."""
    return {
        "cutaway": f"{board_path}/cutaway",
        "board": f"{board_path}/{C.GEOM_BOARD}",
        "holes": f"{board_path}/holes",
    }


def _grow(rec: rr.RecordingStream, path: str, mesh, t_ns: np.ndarray, translation, scale) -> None:
    """``mesh`` at ``path`` from the first of ``t_ns`` [ns] on, posed at each (a growing hole)."""
    rec.set_time(TIMELINE, duration=np.timedelta64(int(t_ns[0]), "ns"))
    rec.log(path, mesh)
    columns = rr.Transform3D.columns(translation=translation, scale=scale)
    rec.send_columns(path, indexes=[time_column(t_ns)], columns=columns)


def _log_cutaway(rec, sc: TrialScene, outcome: TrialOutcome, board_path: str, depth, t_ns) -> None:
    """The board cut away in front of and above the trial's hole (two boxes), the hole's section
    on the cut faces and the target depth (a white line); in the board's frame."""
    m = sc.model
    g = m.geom(C.GEOM_BOARD).id
    gx, gy, gz = m.geom_pos[g]
    hx, hy, hz = m.geom_size[g]
    front, y_h, z_h = m.body_pos[m.body(C.hole_face_body(outcome.hole)).id]
    r = float(m.geom_size[m.geom(C.GEOM_BIT).id][0])
    base = cutaway_paths(board_path)["cutaway"]
    rgba = scene.geom_rgba(m, g)
    y0, y1, z0 = gy - hy, gy + hy, gz - hz
    for name, lo, hi in (
        ("rest", (gx - hx, y_h, z0), (gx + hx, y1, gz + hz)),
        ("below", (gx - hx, y0, z0), (gx + hx, y_h, z_h)),
    ):
        lo, hi = np.array(lo), np.array(hi)
        box = scene.mesh_archetype(meshes.box((hi - lo) / 2), rgba)
        rec.log(f"{base}/{name}", rr.Transform3D(translation=(lo + hi) / 2), box, static=True)
    eps = 2e-4  # in front of the cut faces [m]
    # unit section: x in [0, 1] (scaled by the depth), on the face y = y_h and the face z = z_h
    face_y = [[0, -eps, 0], [1, -eps, 0], [1, -eps, r], [0, -eps, r]]
    face_z = [[0, 0, eps], [1, 0, eps], [1, -r, eps], [0, -r, eps]]
    pos = np.array(face_y + face_z, dtype=float)
    nor = np.array([[0, -1, 0]] * 4 + [[0, 0, 1]] * 4, dtype=float)
    tri = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]], dtype=np.int32)
    section = scene.mesh_archetype(meshes.TriMesh(pos, nor, tri), np.array(HOLE_COLOR))
    grown = np.flatnonzero(depth > 0)
    if grown.size:
        at = np.tile([front, y_h, z_h], (grown.size, 1))
        scale = np.column_stack([depth[grown], np.ones((grown.size, 2))])
        _grow(rec, f"{base}/hole_section", section, t_ns[grown], at, scale)
    x_t, y_c, z_c = front + outcome.target_depth, y_h - 2 * eps, z_h + 2 * eps
    target = [[x_t, y_c, z_h + 2.5 * r], [x_t, y_c, z_c], [x_t, y_h - 2.5 * r, z_c]]
    lines = rr.LineStrips3D([target], radii=[0.0003], colors=[(245, 245, 245)])
    rec.log(f"{base}/target", lines, static=True)


def _log_world(
    rec: rr.RecordingStream, sc: TrialScene, outcome: TrialOutcome, t_ns: np.ndarray
) -> None:
    """The 3D scene at :data:`SCENE_RATE_HZ` (:func:`scene_rows` of the log)."""
    model, log = sc.model, outcome.log
    layout = scene.scene_layout(model)
    board_geom = model.geom(C.GEOM_BOARD).id
    scene.log_scene_static(rec, model, layout, log.qpos[0], alpha={board_geom: BOARD_ALPHA})
    rows = scene_rows(len(t_ns), outcome.rate_hz)
    pre, pre_ns = _stage_preroll(sc, outcome, max(1, round(outcome.rate_hz / SCENE_RATE_HZ)))
    replay = scene.replay_kinematics(model, np.vstack([pre, log.qpos[rows]]))
    scene.send_body_poses(rec, layout, replay, np.r_[pre_ns, t_ns[rows]])
    n_pre = len(pre)  # the trial's rows from here on
    xpos, xmat, site_xpos = replay.xpos[n_pre:], replay.xmat[n_pre:], replay.site_xpos[n_pre:]
    t_ns = t_ns[rows]
    times = time_column(t_ns)

    # The holes: dark cylinders from the board's front face, in the board's frame.
    board_path = layout.body_paths[model.body(C.BODY_WORKPIECE).id]
    radius = float(model.geom_size[model.geom(C.GEOM_BIT).id][0])
    unit_cylinder = scene.mesh_archetype(meshes.cylinder(radius, 0.5), np.array(HOLE_COLOR))
    depth = np.asarray(log["depth"], dtype=float)[rows]
    depths = dict(enumerate(sc.hole_depths))
    depths[outcome.hole] = depth
    q_hole = scene.wxyz_to_xyzw(_Z_TO_X)
    for i, d in sorted(depths.items()):
        path = f"{board_path}/holes/hole_{i}"
        d = np.atleast_1d(np.asarray(d, dtype=float))
        grown = np.flatnonzero(d > 0)
        if not grown.size:
            continue
        face = model.body_pos[model.body(C.hole_face_body(i)).id]
        centres = face + np.outer(d[grown] / 2, [1.0, 0.0, 0.0])
        scales = np.column_stack([np.ones((grown.size, 2)), d[grown]])
        if i == outcome.hole:
            rec.log(path, rr.Transform3D.from_fields(quaternion=q_hole), static=True)
            _grow(rec, path, unit_cylinder, t_ns[grown], centres, scales)
        else:  # drilled before this trial: static
            pose = rr.Transform3D(translation=centres[-1], quaternion=q_hole, scale=scales[-1])
            rec.log(path, pose, unit_cylinder, static=True)

    _log_cutaway(rec, sc, outcome, board_path, depth, t_ns)
    if guided(outcome):  # the tip's path and the straight reach the operator planned
        tip = site_xpos[:, model.site(C.SITE_TCP).id]
        plan = outcome.geometry.planned_path(outcome.approach_gap_m)
        path_lines = rr.LineStrips3D([tip], colors=[(255, 200, 60)], radii=[0.0015])
        rec.log("/world/guide/tip_path", path_lines, static=True)
        plan_lines = rr.LineStrips3D([plan], colors=[(200, 200, 200, 160)], radii=[0.001])
        rec.log("/world/guide/plan", plan_lines, static=True)

    # Force arrows ARROW_OFFSET_M beside their point (fixed in the nearest drawn body carrying it,
    # as of the first row), with a static leader line in that body.
    starts = {}
    for name, site_name in ARROW_SITES.items():
        site = model.site(site_name).id
        body = int(model.site_bodyid[site])
        while body not in layout.body_paths:
            body = int(model.body_parentid[body])
        R = xmat[:, body].reshape(-1, 3, 3)  # world <- body
        off_b = R[0].T @ ARROW_OFFSET_M[name]
        starts[name] = origins = site_xpos[:, site] + R @ off_b
        p0 = R[0].T @ (site_xpos[0, site] - xpos[0, body])
        leader = rr.LineStrips3D([[p0, p0 + off_b]], colors=[(200, 200, 200, 160)], radii=[0.0012])
        rec.log(f"{layout.body_paths[body]}/force_leaders/{name}", leader, static=True)
        path = f"/world/forces/{name}"
        style = rr.Arrows3D.from_fields(colors=[SIGNAL_COLORS[name]], radii=[FORCE_ARROW_RADIUS_M])
        rec.log(path, style, static=True)
        vec = FORCE_ARROW_M_PER_N * force_vectors(outcome, name)[rows]
        columns = rr.Arrows3D.columns(vectors=vec, origins=origins)
        rec.send_columns(path, indexes=[times], columns=columns)
    # The labels (their arrows start within a few cm): one column above the starts, a row apart.
    label_rows = np.arange(0, len(log["t"]), max(1, round(outcome.rate_hz / LABEL_RATE_HZ)))
    label_times = time_column(time_ns(len(log["t"]), outcome.rate_hz)[label_rows])
    column = np.mean([starts[n] for n in LABEL_ORDER], axis=0)
    column[:, 2] = np.max([starts[n][:, 2] for n in LABEL_ORDER], axis=0) + LABEL_ABOVE_M
    for k, name in enumerate(LABEL_ORDER):
        at = column.copy()
        at[:, 2] += (len(LABEL_ORDER) - 1 - k) * LABEL_ROW_M
        path = f"/world/forces/{name}_label"
        dot = dict(colors=[SIGNAL_COLORS[name]], radii=[LABEL_POINT_RADIUS_M], show_labels=True)
        rec.log(path, rr.Points3D.from_fields(**dot), static=True)
        rec.send_columns(path, indexes=[times], columns=rr.Points3D.columns(positions=at))
        labels = [f"{name} {f:.1f} N" for f in force_magnitudes(outcome, name)[label_rows]]
        rec.send_columns(path, indexes=[label_times], columns=rr.Points3D.columns(labels=labels))


def stop_text(outcome: TrialOutcome) -> str | None:
    """The AR display's text after a safety stop (None: no stop)."""
    stop = outcome.safety_stop
    return None if stop is None else f"SAFETY STOP: {stop.value}"


def scene_points(sc: TrialScene, outcome: TrialOutcome) -> dict[str, np.ndarray]:
    """World positions [m] at the start: ``base``, ``tool`` (tip), ``board`` (centre), ``hole``."""
    m = sc.model
    d = mujoco.MjData(m)
    d.qpos[:] = outcome.log.qpos[0]
    mujoco.mj_kinematics(m, d)
    face = m.body(C.hole_face_body(outcome.hole)).id
    return {
        "base": d.xpos[m.body(C.BODY_BASE).id].copy(),
        "tool": d.site_xpos[m.site(C.SITE_TCP).id].copy(),
        "board": d.geom_xpos[m.geom(C.GEOM_BOARD).id].copy(),
        "hole": d.xpos[face].copy(),
    }


def blueprint_for(sc: TrialScene, outcome: TrialOutcome):
    """The trial's layout: time axes over the trial, the cameras on the arm and on the hole."""
    p = scene_points(sc, outcome)
    layout = scene.scene_layout(sc.model)
    paths = cutaway_paths(layout.body_paths[sc.model.body(C.BODY_WORKPIECE).id])
    hide = [paths["board"], f"{paths['holes']}/**", "/world/forces/**"]
    faces = [b for b in layout.bodies if sc.model.body(b).name.startswith("hole_")]
    hide += [f"{layout.body_paths[b]}/**" for b in faces]
    return trial_blueprint(
        guided=guided(outcome),
        duration_s=float(outcome.log["t"][-1]),
        scene=scene_eye(p["base"], p["tool"], p["board"]),
        closeup=closeup_eye(p["hole"]),
        scene_hide=(f"{paths['cutaway']}/**",),
        closeup_hide=tuple(hide),
    )


def record_trial(
    sc: TrialScene,
    outcome: TrialOutcome,
    path: str | Path,
    *,
    recording_id: str,
    name: str | None = None,
) -> Path:
    """Write one trial's ``.rrd`` (blueprint included) to ``path``; returns it. ``recording_id``:
    stable (``"drill_II_seed0_rep00"``); ``name``: shown (default: the id)."""
    path = Path(path)
    t_ns = time_ns(outcome.log.data.shape[0], outcome.rate_hz)
    rec = scene.open_recording(path, recording_id, blueprint_for(sc, outcome))
    try:
        rec.send_recording_name(name or recording_id)
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _log_world(rec, sc, outcome, t_ns)
        _log_plots(rec, outcome, time_column(t_ns), t_ns)
        every = max(1, round(outcome.rate_hz / LABEL_RATE_HZ))
        text = stop_text(outcome)
        hud.log_hud(rec, t_ns, outcome.log, sc.thickness, outcome.target_depth, text, every)
        for ev in outcome.log.events:
            k = round(ev.t * outcome.rate_hz)  # its log row, at the row's time
            t_k = int(time_ns(k + 1, outcome.rate_hz)[k])
            rec.set_time(TIMELINE, duration=np.timedelta64(t_k, "ns"))
            level = "WARN" if ev.kind is EventKind.SAFETY_STOP else "INFO"
            rec.log("/events", rr.TextLog(ev.text, level=level))
    finally:
        rec.flush()
        rec.disconnect()
    return path


class SetRecorder:
    """``on_trial`` of :func:`~cobot_drill.experiments.session.run_set`: ``out_dir/trial_XX.rrd``
    each (the folder made on the first); ``paths`` in trial order, ``seconds`` wall time [s]."""

    def __init__(self, out_dir: str | Path, set_name: str, seed: int):
        self.out_dir = Path(out_dir)
        self.set_name = set_name
        self.seed = seed
        self.paths: list[Path] = []
        self.seconds = 0.0
        self._stage_y: float | None = None  # stage position at the end of the last trial [m]

    def __call__(self, trial, rep: int, outcome: TrialOutcome) -> None:
        t0 = time.perf_counter()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        qadr = int(trial.model.jnt_qposadr[trial.model.joint(C.JOINT_STAGE).id])
        sc = TrialScene.of(trial, stage_from_m=self._stage_y)
        self._stage_y = float(outcome.log.qpos[-1, qadr])
        rid = f"drill_{self.set_name}_seed{self.seed}_rep{rep:02d}"
        name = f"set {self.set_name}, seed {self.seed}, trial {rep + 1} (hole {outcome.hole})"
        out = self.out_dir / f"trial_{rep:02d}.rrd"
        self.paths.append(record_trial(sc, outcome, out, recording_id=rid, name=name))
        self.seconds += time.perf_counter() - t0


def open_viewer(paths: list[Path]) -> subprocess.Popen:
    """Open the Rerun viewer on recordings (a detached ``rerun`` process)."""
    return subprocess.Popen([sys.executable, "-m", "rerun_cli", *map(str, paths)])
