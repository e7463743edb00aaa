"""cobot_drill.recording: trial .rrd files read back with rerun.chunk.RrdReader.

One normal set II trial and one trial that hits a safety stop are run once per module and recorded;
the tests check the file's layout, its blueprint, and its content against the trial's own log.
"""

from __future__ import annotations

import collections
import copy
import dataclasses

import mujoco
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from cobot_drill import constants as C
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.parameter_sets import get_set
from cobot_drill.experiments.trial import DrillingTrial, TrialPhase, load_trial_config
from cobot_drill.loop.events import Event, EventKind
from cobot_drill.recording import (
    HUD_PX_PER_M,
    TrialScene,
    hud,
    meshes,
    record_trial,
    scene,
    time_ns,
)
from cobot_drill.recording.stage import stage_slide
from cobot_drill.recording.trial import (
    BOARD_ALPHA,
    FORCE_ARROW_M_PER_N,
    SCENE_RATE_HZ,
    scene_rows,
)
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material


@pytest.fixture(scope="module", autouse=True)
def strict():
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(False)


def _run(robot, m, b, path, rid):
    trial = DrillingTrial(
        robot, AdmittancePair(m=m, b=b), load_human(), load_material(), load_trial_config()
    )
    outcome = trial.run(0, np.random.default_rng([0, 0]))
    sc = TrialScene.of(trial)
    record_trial(sc, outcome, path, recording_id=rid)
    return sc, outcome, path


@pytest.fixture(scope="module")
def normal(robot, tmp_path_factory):
    s = get_set("II")
    return _run(robot, s.m, s.b, tmp_path_factory.mktemp("rec") / "trial_II.rrd", "test_II")


@pytest.fixture(scope="module")
def stopped(robot, tmp_path_factory):
    # unstable (sigma > 0) and stopped by the safety layer: while the bit cuts, the material's
    # removal damps the loop, so the pair is well below the boundary
    return _run(robot, 50.0, 200.0, tmp_path_factory.mktemp("rec") / "trial_stop.rrd", "test_stop")


def _chunks(path) -> dict[str, list[pa.RecordBatch]]:
    out: dict[str, list[pa.RecordBatch]] = collections.defaultdict(list)
    for ch in RrdReader(path).stream():
        out[str(ch.entity_path)].append(ch.to_record_batch())
    return out


def _series(path, entity: str, component: str) -> tuple[np.ndarray, list]:
    """(sim_time [ns], values) of a temporal component, in time order."""
    t, v = [], []
    for rb in _chunks(path)[entity]:
        if "sim_time" in rb.schema.names and component in rb.schema.names:
            t += rb.column("sim_time").cast(pa.int64()).to_pylist()
            v += rb.column(component).to_pylist()
    order = np.argsort(t, kind="stable")
    return np.asarray(t)[order], [v[i] for i in order]


def _static(path, entity: str, component: str) -> list:
    for rb in _chunks(path)[entity]:
        if "sim_time" not in rb.schema.names and component in rb.schema.names:
            return rb.column(component).to_pylist()[0]
    raise KeyError(f"{entity}:{component} not static")


def test_entity_paths_and_archetypes(normal):
    sc, outcome, path = normal
    schema = RrdReader(path).store().schema()
    paths = set(map(str, schema.entity_paths()))
    layout = scene.scene_layout(sc.model)
    board = layout.body_paths[sc.model.body(C.BODY_WORKPIECE).id]
    expected = {
        *layout.geom_paths.values(),
        *layout.body_paths.values(),
        f"{board}/holes/hole_{outcome.hole}",
        f"{board}/cutaway/rest",
        f"{board}/cutaway/below",
        f"{board}/cutaway/hole_section",
        "/world/forces/F_int",
        "/world/forces/F_h",
        "/world/forces/F_contact",
        *(f"/plots/force/{s}" for s in ("F_int", "F_h", "F_contact")),
        "/plots/velocity/v",
        "/plots/velocity/v_ref",
        "/plots/depth/depth",
        "/plots/depth/target",
        "/plots/distance/distance",
        "/plots/effort/E_h",
        "/plots/force/phases/0_driving",
        "/plots/force/phases/1_penetration",
        "/plots/force/phases/2_withdrawal",
        "/plots/joint_error",
        *(f"/plots/joints/{j}" for j in C.ARM_JOINTS),
        hud.PATH_CANVAS,
        hud.PATH_ACTIVE,
        hud.PATH_DISTANCE,
        hud.PATH_RED,
        hud.PATH_WHITE,
        hud.PATH_BLUE,
        hud.PATH_RED_FILL,
        hud.PATH_WHITE_FILL,
        hud.PATH_BLUE_FILL,
        hud.PATH_DEPTH_TEXT,
        "/events",
    }
    assert expected <= paths, sorted(expected - paths)
    # Every visual geom of the scene (arm, tool, board, stage, floor) is drawn.
    names = {sc.model.geom(g).name for g in layout.geoms}
    assert {"link_2_geom", "drill_housing_geom", "bit_geom", "board_geom", "floor"} <= names
    assert {"stage_table_geom", "handle_grip_geom"} <= names
    archetypes = {a.rsplit(".", 1)[-1] for a in schema.archetypes()}
    assert {
        "Mesh3D",
        "Transform3D",
        "Arrows3D",
        "LineStrips3D",
        "Scalars",
        "SeriesLines",
        "Boxes2D",
        "Image",
        "Points2D",
        "TextLog",
    } <= archetypes
    # no outline-only primitives left in the 3D scene
    assert not {"Capsules3D", "Boxes3D", "Cylinders3D", "Ellipsoids3D"} & archetypes
    cols = set(schema.column_names())
    assert "/plots/force/F_int:SeriesLines:names" in cols
    assert _static(path, "/plots/force/F_int", "SeriesLines:names") == ["F_int [N]"]
    assert _static(path, "/plots/depth/depth", "SeriesLines:names") == ["depth [mm]"]
    assert _static(path, "/plots/joints/j4", "SeriesLines:names") == [
        "j4 q_ref [rad]",
        "j4 q [rad]",
    ]


def _u32(rgba) -> int:
    r, g, b, a = (int(c) for c in rgba)
    return (r << 24) | (g << 16) | (b << 8) | a


def test_geom_meshes_come_from_the_model(normal):
    sc, _, path = normal
    m = sc.model
    layout = scene.scene_layout(m)
    board = m.geom(C.GEOM_BOARD).id
    v = np.array(_static(path, layout.geom_paths[board], "Mesh3D:vertex_positions"))
    np.testing.assert_allclose(v.max(axis=0), m.geom_size[board], rtol=1e-6)
    np.testing.assert_allclose(v.min(axis=0), -m.geom_size[board], rtol=1e-6)
    rgba = scene.geom_rgba(m, board)
    rgba[3] = BOARD_ALPHA
    assert _static(path, layout.geom_paths[board], "Mesh3D:albedo_factor") == [_u32(rgba)]
    link = m.geom("link_2_geom").id  # a capsule: solid, opaque, in the model's colour
    assert _static(path, layout.geom_paths[link], "Mesh3D:albedo_factor") == [
        _u32(scene.geom_rgba(m, link))
    ]
    v = np.array(_static(path, layout.geom_paths[link], "Mesh3D:vertex_positions"))
    r, h = m.geom_size[link][:2]
    assert v[:, 2].max() == pytest.approx(h + r, rel=1e-5)
    assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(r, rel=1e-5)
    n = np.array(_static(path, layout.geom_paths[link], "Mesh3D:vertex_normals"))
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    bit = m.geom(C.GEOM_BIT).id
    v = np.array(_static(path, layout.geom_paths[bit], "Mesh3D:vertex_positions"))
    assert v[:, 2].max() - v[:, 2].min() == pytest.approx(2 * m.geom_size[bit][1], rel=1e-6)
    # the floor is cut to the scene and drawn in its checker texture's mean colour, not white
    floor = m.geom("floor").id
    v = np.array(_static(path, layout.geom_paths[floor], "Mesh3D:vertex_positions"))
    assert np.ptp(v[:, 0]) < 2.5 and np.ptp(v[:, 1]) < 2.5  # the model's plane is 6 m x 6 m
    r, g, b, _ = scene.geom_rgba(m, floor)
    assert max(r, g, b) < 128


def test_hole_grows_with_the_logged_depth(normal):
    sc, outcome, path = normal
    board = scene.scene_layout(sc.model).body_paths[sc.model.body(C.BODY_WORKPIECE).id]
    t, scale = _series(path, f"{board}/holes/hole_{outcome.hole}", "Transform3D:scale")
    rows = scene_rows(len(outcome.log["t"]), outcome.rate_hz)
    depth = outcome.log["depth"][rows]
    grown = np.flatnonzero(depth > 0)
    np.testing.assert_array_equal(t, time_ns(len(outcome.log["t"]), outcome.rate_hz)[rows][grown])
    np.testing.assert_allclose([s[0][2] for s in scale], depth[grown], rtol=1e-6)
    _, sec = _series(path, f"{board}/cutaway/hole_section", "Transform3D:scale")
    assert sec[-1][0][0] == pytest.approx(outcome.final_depth, rel=1e-6)


def test_force_arrows_are_the_logged_forces(normal):
    _, outcome, path = normal
    rows = scene_rows(len(outcome.log["t"]), outcome.rate_hz)
    for name, sign in (("F_int", 1.0), ("F_h", 1.0), ("F_contact", -1.0)):
        _, vec = _series(path, f"/world/forces/{name}", "Arrows3D:vectors")
        x = np.array([v[0][0] for v in vec])
        F = outcome.log[name][rows]
        np.testing.assert_allclose(x, sign * FORCE_ARROW_M_PER_N * F, atol=1e-6)


def test_stage_slide_before_the_trial(normal, tmp_path):
    """A trial whose stage slid from another hole shows the slide before t = 0, from the previous
    position to the logged one."""
    sc, outcome, _ = normal
    m = sc.model
    qadr = m.jnt_qposadr[m.joint(C.JOINT_STAGE).id]
    y_to = float(outcome.log.qpos[0, qadr])
    moved = Event(0.0, EventKind.STAGE_MOVED, {"hole": 0, "distance_mm": 100.0, "duration_s": 0.6})
    log = dataclasses.replace(outcome.log, events=(moved, *outcome.log.events))
    again = dataclasses.replace(outcome, log=log)
    sc2 = dataclasses.replace(sc, stage_from_m=y_to + 0.1)
    p = record_trial(sc2, again, tmp_path / "slide.rrd", recording_id="slide")
    carriage = scene.scene_layout(m).body_paths[m.body("stage_carriage").id]
    t, tr = _series(p, carriage, "Transform3D:translation")
    y = np.array([v[0][1] for v in tr])
    pre = t < 0
    assert pre.sum() == round(0.6 * SCENE_RATE_HZ)  # the scene's rate
    assert t[0] == -round(0.6 * 1e9)
    y0 = float(m.body_pos[m.body("stage_base").id][1])  # carriage y = base y + stage_y
    assert y[0] == pytest.approx(y0 + y_to + 0.1, abs=1e-6)
    assert abs(y[pre][-1] - (y0 + y_to)) < 2e-3  # the servo has (nearly) arrived at t = 0
    assert np.all(np.diff(y[pre]) <= 1e-9)  # monotonic slide, no overshoot


def test_stage_slide_matches_mujoco(normal):
    """Independent check of the slide's dynamics: MuJoCo stepping the same model (no gravity, the
    arm unactuated and at rest) from the same start."""
    sc, _, _ = normal
    m = copy.deepcopy(sc.model)
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    qadr = m.jnt_qposadr[m.joint(C.JOINT_STAGE).id]
    d.qpos[qadr] = 0.05
    d.ctrl[m.actuator(C.ACTUATOR_STAGE).id] = -0.05
    rate = 500.0
    per = round(1 / (rate * m.opt.timestep))
    ref = []
    for _ in range(300):
        ref.append(d.qpos[qadr])
        mujoco.mj_step(m, d, nstep=per)
    y = stage_slide(sc.model, 0.05, -0.05, 300 / rate, rate)
    np.testing.assert_allclose(y, ref, atol=5e-4)


def test_recorded_drill_pose_reproduces_the_logged_tip_position(normal):
    """Independent check of the 3D poses: the TCP from the recorded drill pose equals log x."""
    sc, outcome, path = normal
    m = sc.model
    drill = m.body(C.BODY_DRILL).id
    tcp = m.site(C.SITE_TCP).id
    assert m.site_bodyid[tcp] == drill
    layout = scene.scene_layout(m)
    _, trans = _series(path, layout.body_paths[drill], "Transform3D:translation")
    _, quat = _series(path, layout.body_paths[drill], "Transform3D:quaternion")
    p = np.array([x[0] for x in trans], dtype=float)
    q_xyzw = np.array([x[0] for x in quat], dtype=float)
    x_tip = np.empty(len(p))
    for k in range(len(p)):
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, np.r_[q_xyzw[k, 3], q_xyzw[k, :3]])
        x_tip[k] = p[k, 0] + R[:3] @ m.site_pos[tcp]
    # The logged qpos row is the state after the last physics step, x is MuJoCo's site_xpos of
    # the state before it (mj_step computes positions before integrating): they differ by at most
    # one 0.5 ms step of motion, plus float32 storage.
    rows = scene_rows(len(outcome.log["t"]), outcome.rate_hz)  # the scene's rows (100 Hz)
    assert len(rows) == len(p)
    x, v = outcome.log["x"][rows], outcome.log["v"][rows]
    lag = 2.0 * np.abs(v) * m.opt.timestep + 3e-6
    assert np.all(np.abs(x_tip - x) <= lag)
    assert np.median(np.abs(x_tip - x)) < 1e-5


def test_the_stored_blueprint_applies_to_the_recording(normal):
    """The viewer applies a file's default blueprint to the recordings of its application: one
    blueprint and one recording, of the same application, the recording under its given id."""
    _, _, path = normal
    reader = RrdReader(path)
    (bp,), (rec,) = reader.blueprints(), reader.recordings()
    assert bp.application_id == rec.application_id
    assert rec.recording_id == "test_II"


def test_F_int_equals_the_trial_log_sample_for_sample(normal):
    _, outcome, path = normal
    t, v = _series(path, "/plots/force/F_int", "Scalars:scalars")
    np.testing.assert_array_equal(np.array([x[0] for x in v]), outcome.log["F_int"])
    np.testing.assert_array_equal(t, time_ns(len(outcome.log["t"]), outcome.rate_hz))
    np.testing.assert_allclose(t * 1e-9, outcome.log["t"], atol=1e-9)


def test_time_rows_match_duration_times_rate(normal):
    _, outcome, path = normal
    duration = float(outcome.log["t"][-1])
    n_expected = round(duration * outcome.rate_hz) + 1
    for entity in ("/plots/force/F_int", "/plots/joints/j2"):
        t, _ = _series(path, entity, "Scalars:scalars")
        assert len(t) == len(np.unique(t)) == n_expected, entity
    # the 3D scene at SCENE_RATE_HZ: every 5th row at 500 Hz, and the last
    t, _ = _series(path, "/world/drill", "Transform3D:translation")
    t_all = time_ns(n_expected, outcome.rate_hz)
    np.testing.assert_array_equal(t, t_all[scene_rows(n_expected, outcome.rate_hz)])
    assert len(t) == (n_expected - 1) // 5 + 1 + ((n_expected - 1) % 5 != 0)
    assert 7.0 < duration < 15.0


def test_hud_blue_bar_ends_at_final_depth(normal):
    _, outcome, path = normal
    t, half = _series(path, hud.PATH_BLUE, "Boxes2D:half_sizes")
    _, centers = _series(path, hud.PATH_BLUE, "Boxes2D:centers")
    width = 2 * half[-1][0][0]
    shown = float(outcome.log["display_depth"][-1])  # the depth the operator sees
    assert width == pytest.approx(shown * HUD_PX_PER_M, rel=1e-6)
    assert width == pytest.approx(shown * 1e3 * 30.0, rel=1e-6)  # 30 px/mm
    # Grows right to left: its right edge stays on the board surface.
    assert centers[-1][0][0] + half[-1][0][0] == pytest.approx(hud.BAR_RIGHT, abs=1e-3)
    # Shown from the first contact on, while the distance display ends there.
    t_contact = next(e.t for e in outcome.log.events if e.kind is EventKind.CONTACT)
    assert t[0] == pytest.approx(t_contact * 1e9, abs=2.5e6)
    t_dist, labels = _series(path, hud.PATH_DISTANCE, "Points2D:labels")
    assert t_dist[-1] < t[0] and labels[0][0].startswith("distance to workpiece  95")
    # White bar = the target depth, red bar = the rest of the board.
    _, white = _series(path, hud.PATH_WHITE, "Boxes2D:half_sizes")
    _, red = _series(path, hud.PATH_RED, "Boxes2D:half_sizes")
    assert 2 * white[0][0][0] == pytest.approx(outcome.target_depth * HUD_PX_PER_M, rel=1e-6)
    assert 2 * (red[0][0][0] + white[0][0][0]) == pytest.approx(0.010 * HUD_PX_PER_M, rel=1e-6)


def test_blue_bar_geometry():
    mins, sizes = hud.blue_bar(np.array([0.0, 0.005]))
    np.testing.assert_allclose(sizes[:, 0], [0.0, 150.0])
    np.testing.assert_allclose(mins[:, 0] + sizes[:, 0], hud.BAR_RIGHT)


def test_events_are_text_log_entries_at_their_time(normal):
    _, outcome, path = normal
    t, text = _series(path, "/events", "TextLog:text")
    assert [x[0] for x in text] == [e.text for e in outcome.log.events]
    np.testing.assert_allclose(np.asarray(t) * 1e-9, [e.t for e in outcome.log.events], atol=1e-9)
    assert "trial complete" in {x[0] for x in text}


def test_safety_stop_recording_opens_and_has_the_stop_event(stopped):
    _, outcome, path = stopped
    assert outcome.safety_stop is not None
    schema = RrdReader(path).store().schema()  # needs the footer: the file is complete
    assert "/events" in set(map(str, schema.entity_paths()))
    t, text = _series(path, "/events", "TextLog:text")
    _, level = _series(path, "/events", "TextLog:level")
    msgs = [x[0] for x in text]
    (stop,) = [e for e in outcome.log.events if e.kind is EventKind.SAFETY_STOP]
    assert stop.text in msgs
    k = msgs.index(stop.text)
    assert level[k] == ["WARN"]
    assert t[k] * 1e-9 == pytest.approx(outcome.stop_time, abs=1e-9)
    # The green circle is cleared at the stop (controller no longer active).
    t_clear, _ = _series(path, hud.PATH_ACTIVE, "Clear:is_recursive")
    assert list(t_clear) == [t[k]]
    phase = outcome.log["phase"]
    assert phase[-1] == TrialPhase.STOPPED


def test_same_trial_gives_identical_signal_content(normal, tmp_path):
    sc, outcome, path = normal
    again = record_trial(sc, outcome, tmp_path / "again.rrd", recording_id="test_II")

    def content(p):
        """Each entity's rows, whatever chunks the batcher cut them into (its flushes are timed,
        so under load the same rows may be split differently)."""
        out = collections.defaultdict(list)
        for entity, rbs in _chunks(p).items():
            for rb in rbs:
                keep = sorted(n for n in rb.schema.names if n != "rerun.controls.RowId")
                cols = {n: rb.column(n).to_pylist() for n in keep}
                out[entity] += [repr([(n, cols[n][i]) for n in keep]) for i in range(rb.num_rows)]
        return {entity: sorted(rows) for entity, rows in out.items()}

    assert content(again) == content(path)
    assert "log_time" not in RrdReader(path).store().schema().column_names()


_MESHES = [
    ("box", lambda: meshes.box([0.03, 0.02, 0.01]), 8 * 0.03 * 0.02 * 0.01),
    (
        "cylinder",
        lambda: meshes.cylinder(0.02, 0.05),
        # the inscribed N-gon's area times the length
        meshes.N_AROUND / 2 * 0.02**2 * np.sin(2 * np.pi / meshes.N_AROUND) * 0.1,
    ),
    ("sphere", lambda: meshes.sphere(0.03), 4 / 3 * np.pi * 0.03**3),
    ("ellipsoid", lambda: meshes.ellipsoid([0.03, 0.02, 0.01]), 4 / 3 * np.pi * 6e-6),
    ("capsule", lambda: meshes.capsule(0.02, 0.05), np.pi * 0.02**2 * 0.1 + 4 / 3 * np.pi * 8e-6),
]


@pytest.mark.parametrize(("name", "make", "volume"), _MESHES, ids=[m[0] for m in _MESHES])
def test_meshes_are_closed_outward_and_enclose_the_primitive_volume(name, make, volume):
    """Independent references: the divergence theorem (a closed mesh with outward, CCW triangles
    has the solid's volume; sphere-like meshes within their polygonal approximation) and, for
    these convex shapes centred at the origin, every face pointing away from the centre."""
    mesh = make()
    p = mesh.positions[mesh.triangles]  # (T, 3, 3)
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    vol = np.einsum("ij,ij->i", p[:, 0], cross).sum() / 6
    tol = 1e-9 if name in ("box", "cylinder") else 0.03
    assert vol == pytest.approx(volume, rel=tol)
    area = np.linalg.norm(cross, axis=1)
    keep = area > 1e-14  # the poles' degenerate triangles
    centroid = p.mean(axis=1)[keep]
    assert np.all(np.einsum("ij,ij->i", centroid, cross[keep]) > 0)
    # vertex normals agree with the faces they belong to
    face_n = cross[keep] / area[keep, None]
    vn = mesh.normals[mesh.triangles[keep]].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", face_n, vn) > 0.5)


def test_palette_and_report_style_share_one_colour_per_set():
    from cobot_drill.recording import palette
    from cobot_drill.report import style

    sets = [palette.SET_COLORS[n] for n in ("I", "II", "III")]
    assert len(set(sets)) == 3
    assert style.set_color("II") == tuple(c / 255 for c in palette.SET_COLORS["II"])
    assert style.set_color("custom", 1) == palette.to_mpl(palette.EXTRA_SET_COLORS[1])
    assert len(set(palette.JOINT_COLORS)) == C.N_ARM
    assert palette.lighter((0, 100, 200), 0.5) == (128, 178, 228)
    assert style.axis_label("F_h") == "F_h [N]" and style.axis_label("x", "m") == "x [m]"
    with pytest.raises(KeyError, match="known: F_int"):
        style.signal_color("nope")
    import matplotlib

    with style.figure_style():
        assert matplotlib.rcParams["legend.fontsize"] == 8
        cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
        assert tuple(cycle[0]) == style.set_color("I")


def test_paper_task_with_own_free_axes_is_recorded(robot, tmp_path):
    """An own controller freeing y beside x in the paper's task (r = 2, not the guide task): the
    recording completes, its force arrows along d as in the paper's task (the guide task's 3-D
    arrows and lateral plots need its three axes: (n, 2) @ the 3-D frame raised in matmul)."""
    from cobot_drill.control.spec import ControllerSpec
    from cobot_drill.recording.trial import force_vectors

    spec = ControllerSpec(axis_modes=("admittance", "admittance", "held"))
    trial = DrillingTrial(robot, AdmittancePair(m=20.0, b=900.0), load_human(), load_material(),
                          load_trial_config(), controller=spec)  # fmt: skip
    outcome = trial.run(0, np.random.default_rng([0, 0]))
    assert outcome.log.axes["F_int_axes"].shape[1] == 2
    vec = force_vectors(outcome, "F_int")
    np.testing.assert_array_equal(vec, np.outer(outcome.log["F_int"], outcome.geometry.direction))
    p = record_trial(TrialScene.of(trial), outcome, tmp_path / "xy.rrd", recording_id="xy")
    assert p.stat().st_size > 0
