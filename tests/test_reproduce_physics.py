"""The report's stage on the arm's physics and the task's workspace (issue 14): its rows are the
library's analysis of the physical iiwa, computed here independently at the smallest settings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cobot_drill.analysis.workspace import robust_corners, select_poses, task_poses
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.identification import sensitivity as S
from cobot_drill.identification.plant import episode_loop_at
from cobot_drill.identification.sweep import SweepConfig
from cobot_drill.model.robots import build_robot, load_named_robot, load_robot_spec
from cobot_drill.report.pipeline import QUICK_TASK_POSES, ReproduceConfig, Reproduction
from cobot_drill.report.stages import Stage, arm_physics

POSES = ("drive -95 mm", "drive +0 mm")
#: The smallest stage: J2 only, 4 stepped sines 0.5-20 Hz; 2 tip-stiffness frequencies; the
#: sourced stiffness and tool only; two poses on a 4 x 6 grid.
TINY = dataclasses.replace(
    ReproduceConfig.make(quick=True),
    physics_sweep_config=SweepConfig(joints=(2,), fmin=0.5, nfreq=4, multisine_below_hz=0.0),
    stiffness_freqs_hz=(0.0, 5.0),
    sens_scales=(1.0,),
    sens_tool_extra_kg=(0.0,),
    workspace_poses=POSES,
    workspace_n_m=4,
    workspace_n_b=6,
)


@pytest.fixture(scope="module")
def stage(tmp_path_factory):
    out = tmp_path_factory.mktemp("physics") / "report"
    out.mkdir()
    rep = Reproduction(out, TINY, progress=lambda s: None)
    rep.run_stage(Stage.of(arm_physics))
    rep.write_report(1.0)
    return rep, {r.quantity: r for r in rep.rows}


def test_identification_rows_check_the_issues_tolerance(stage):
    _, rows = stage
    for case in ("nominal", "hand 5 kg", "tool +2 kg"):
        r = rows[f"iiwa7_physical: T2 at θ_nom, {case} (reported link), 0.01–20 Hz vs paper"]
        if case == "nominal":  # the issue's check: the arm as the paper identified it
            assert r.tolerance == "≤ 0.5 dB, ≤ 3°" and r.passed in (True, False)
        else:  # a payload's deviation is what the sweep measures: no verdict
            assert r.passed is None and "measured" in r.tolerance
        assert r.paper == "(25.69 s + 749.3)/(s² + 29.04 s + 752.7)"
        db, deg = (float(x) for x in r.ours.split("; ")[1].replace(" dB", "").rstrip("°")
                   .split(", "))  # fmt: skip
        if case == "nominal":
            assert r.passed == (db <= 0.5 and deg <= 3.0)


def test_nominal_T2_row_meets_the_issues_tolerance(stage):
    """Issue 24, item 2: the reported link's T2 at θ_nom within 0.5 dB / 3° of the paper's."""
    _, rows = stage
    assert rows["iiwa7_physical: T2 at θ_nom, nominal (reported link), 0.01–20 Hz vs paper"].passed


def test_tip_stiffness_rows_physical_below_ideal(stage):
    _, rows = stage
    vals = {}
    for name in ("iiwa7", "iiwa7_physical"):
        r = rows[f"arm stiffness at the tip along the axis, {name}: static / lowest over 1–20 Hz"]
        assert r.passed is None
        vals[name] = float(r.ours.split(" / ")[0])
    assert vals["iiwa7"] == pytest.approx(1.94e5, rel=0.02)  # the JPC's stiffness at θ_nom
    assert vals["iiwa7_physical"] < vals["iiwa7"] / 5  # the joints' springs in series


def test_sensitivity_rows_are_the_changed_robots_analysis(stage):
    _, rows = stage
    spec = load_robot_spec("iiwa7_physical")
    loop = episode_loop_at(build_robot(spec), k_eq=17000.0)
    ideal = episode_loop_at(build_robot(dataclasses.replace(spec, physics=None)), k_eq=17000.0)
    corners = robust_corners()[0]
    c00, c541 = corners[0], corners[-1]
    assert (c00.m_eq, c00.b_eq, c541.m_eq, c541.b_eq) == (0.0, 0.0, 5.0, 41.0)
    for m in (20.0, 50.0):
        r = rows[f"b_min at m = {m:g}, k_eq = 17000 (corners (0,0), (5,41)), the robot as "
                 "simulated: iiwa7_physical vs iiwa7"]  # fmt: skip
        expect = " / ".join(f"{loop.lowest_stable_b(m, (c,), 17000.0):.0f}" for c in (c00, c541))
        expect += " vs " + " / ".join(f"{ideal.lowest_stable_b(m, (c,), 17000.0):.0f}"
                                      for c in (c00, c541))  # fmt: skip
        assert r.ours == expect + " N·s/m"


def test_workspace_rows_are_the_per_pose_analysis(stage):
    _, rows = stage
    robot = load_named_robot("iiwa7_physical")
    poses = select_poses(task_poses(robot)[0], POSES)
    corners, k_eqs = robust_corners()
    loops = {(p.label, k): episode_loop_at(robot, p.q, k) for p in poses for k in k_eqs}
    for m in (20.0, 50.0):
        per_pose = [max(loops[p.label, k].lowest_stable_b(m, corners, k) for k in k_eqs)
                    for p in poses]  # fmt: skip
        r = rows[f"workspace (iiwa7_physical, 2 poses): lowest b robust at every pose, m = {m:g}"]
        assert r.ours.startswith(f"{max(per_pose):.0f} N·s/m")
        assert poses[int(np.argmax(per_pose))].label in r.ours
    for name, s in load_sets().items():
        ok = [all(loops[p.label, k].stable(s.m, s.b, c, k) for k in k_eqs for c in corners)
              for p in poses]  # fmt: skip
        r = rows[f"workspace (iiwa7_physical): set {name} (m={s.m:g}, b={s.b:g}) robustly "
                 "stable at every task pose"]  # fmt: skip
        assert r.ours == f"{'yes' if all(ok) else 'no'} ({sum(ok)}/2 poses)"


def test_report_carries_the_section_and_figures(stage):
    rep, _ = stage
    md = (rep.out / "report.md").read_text()
    assert "The arm's physics and the task's workspace (robot iiwa7_physical)" in md
    assert "Quick mode:" in md and "the workspace 2 of the task's poses" in md
    for fig in ("arm_physics_payload_bode.png", "arm_physics_sensitivity.png",
                "arm_physics_workspace_map.png"):  # fmt: skip
        assert f"figures/{fig}" in md and (rep.out / "figures" / fig).stat().st_size > 5000
    for f in ("identification/payload_study.json", "tip_stiffness/tip_stiffness.json",
              "sensitivity/sensitivity.json", "workspace/workspace_map.json"):  # fmt: skip
        assert (rep.out / "arm_physics" / f).is_file()
    assert "beyond the paper: arm physics and workspace" in rep.stage_times


def test_quick_mode_reduces_the_stage_and_its_poses_exist():
    q, full = ReproduceConfig.make(quick=True), ReproduceConfig.make(quick=False)
    assert q.physics_sweep().nfreq < full.physics_sweep().nfreq
    assert q.physics_sweep().fmin > full.physics_sweep().fmin
    assert len(q.stiffness_freqs_hz) < len(full.stiffness_freqs_hz)
    assert len(q.sens_scales) < len(full.sens_scales) and not q.sens_assumptions
    assert full.workspace_poses is None and q.workspace_n_m < full.workspace_n_m
    poses = task_poses(load_named_robot("iiwa7_physical"))[0]
    assert [p.label for p in select_poses(poses, QUICK_TASK_POSES)] == list(QUICK_TASK_POSES)


def test_side_by_side_table_is_both_arms(stage):
    """Issue 24, item 6: the two arms in one table; the b_min cells are each robot's analysis
    and the damping range is the damping variants' (the stiffness kept)."""
    rep, _ = stage
    md = (rep.out / "report.md").read_text()
    head = "| quantity | iiwa7 (the paper's assumptions) | iiwa7_physical (calibrated) |"
    assert head in md
    table = md[md.index(head) :].split("\n\n")[0]
    spec = load_robot_spec("iiwa7_physical")
    phys = S.b_min_row(spec)
    ideal = S.b_min_row(dataclasses.replace(spec, physics=None))
    k = S.study_key(20.0, S.CORNERS[0])
    assert f"| b_min [N·s/m], m = 20, corner (0, 0) | {ideal[k]:.0f} | {phys[k]:.0f} |" in table
    assert "| T2 at θ_nom vs the paper's (goal 0.5 dB / 3°) |" in table
    rows = [S.b_min_row(S.damping_variant(spec, s)) for s in S.DAMPING_SCALES]
    lo, hi = (f"{f(v for r in rows for v in r.values()):.0f}" for f in (min, max))
    assert f"| b_min over joint damping x0.5–x3 [N·s/m] | - (no joint damping) | {lo}–{hi} |" in (
        table
    )


def test_the_experiment_on_both_arms(stage):
    """Issue 24, item 6: the paper's findings on the ideal and the physical arm side by side, and
    the A_V mechanism's poles on the physical arm (each pair's ζ the analysis' own)."""
    rep, _ = stage
    md = (rep.out / "report.md").read_text()
    head = "| finding | iiwa7 | iiwa7_physical |"
    assert head in md
    table = md[md.index(head) :].split("\n\n")[0].splitlines()[2:]
    assert len(table) >= 6 and all(row.count("hold") >= 2 for row in table)
    assert "| pair | m [kg] | b [N·s/m] | ζ | f [Hz] | A_V [mm/s] |" in md
