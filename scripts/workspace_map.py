"""The robust region over the task's workspace, not one pose (issue 14, item 5).

For the robot's poses of the task - the drive path (the tip from 95 mm behind the board to the
board), the four hole locations, and a grid of start poses around theta_nom within its reach, the
tool's orientation held (cobot_drill.analysis.workspace) - prints and writes the k_i and G along
the drilling axis, the lowest b robustly stable at m = 20 and 50 kg (every corner of the paper's
human bounds, k_eq = 401 and 17000 N/m, the analysis of the robot as simulated at that pose), and
over a grid of (m, b) the pairs robustly stable at every pose. --identify N also re-runs the sine
sweep identification at N poses (the drive's start, the outer hole, the least favourable pose) to
show whether the T_i move. --trial runs one drilling trial at theta_nom and one at the least
favourable pose (the board moved there), m = 20 kg and b halfway between the two poses' lowest
robust b (robust at theta_nom, not over the task), and prints depth, A_V and any safety stop.
Writes DIR/workspace_map.json and DIR/workspace_map.png into a new folder (default: a new folder
under runs/; it appears only once complete).
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.config import toml_source
from cobot_drill.control.spec import load_controller_spec
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir, to_jsonable
from cobot_drill.run.provenance import with_provenance


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    cli.add_robot_argument(p, "arm (its drilling scene)")
    p.add_argument("--n-m", type=cli.integer(2, 200), default=24, help="masses of the grid")
    p.add_argument("--n-b", type=cli.integer(2, 400), default=48, help="dampings of the grid")
    p.add_argument(
        "--identify",
        type=cli.integer(0, 3),
        default=0,
        help="poses at which the identification is re-run (about a minute each)",
    )
    p.add_argument(
        "--trial",
        action="store_true",
        help="also one drilling trial at the least favourable pose (m = 20 kg) and one at "
        "theta_nom, with b halfway between their lowest robust b (a rigid-joint robot only)",
    )
    cli.add_controller_argument(p)
    p.add_argument("--workers", type=cli.workers(), default=0, help="processes of the sweeps")
    p.add_argument(
        "--out",
        type=cli.out_folder(),
        default=None,
        help="output folder, new or empty (default: a new folder under runs/)",
    )
    return p


def pose_trials(robot, poses, wmap, spec) -> dict:
    """One trial at theta_nom and one at the least favourable pose (m = masses[0]), b halfway
    between their lowest robust b: robust at theta_nom, not over the task."""
    i_nom = next(i for i, p in enumerate(poses) if not any(p.offset_m))
    worst = wmap.worst_pose(0)
    i_worst = poses.index(worst)
    m = float(wmap.masses[0])
    b_nom, b_worst = float(wmap.b_min[i_nom, 0]), float(wmap.b_min[i_worst, 0])
    b = 0.5 * (b_nom + b_worst)
    cfg = load_trial_config()
    human, material = load_human(), load_material(cfg.material)
    trials = []
    for i in (i_nom, i_worst):
        pose = poses[i]
        res = run_set(robot_at_pose(robot, pose), pose.label, AdmittancePair(m=m, b=b), human,
                      material, cfg, reps=1, seed=0, progress=cli.progress(print),
                      controller=spec)  # fmt: skip
        t = res.metrics[0]
        trials.append({"pose": pose.label, "m_kg": m, "b_N_s_per_m": b,
                       "robust_b_min_N_s_per_m": float(wmap.b_min[i, 0]),
                       "completed": t.completed, "safety_stop": t.safety_stop,
                       "depth_mm": t.depth_mm, "A_V_mm_s": 1e3 * t.A_V,
                       "A_V_rms_mm_s": 1e3 * t.A_V_rms, "contact_losses": t.contact_losses,
                       "mean_F_h_drive_N": t.mean_F_h_drive,
                       "E_h_drive_J": t.E_h_drive})  # fmt: skip
    return {"pair": {"m_kg": m, "b_N_s_per_m": b}, "trials": trials}


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    check_workers(args)
    robot = load_named_robot(args.robot)
    if args.trial and robot.elastic:
        raise cli.UsageError(
            f"argument --trial: robot {robot.name!r} has elastic joints; the trial at another "
            "pose needs a rigid-joint robot (e.g. iiwa7)"
        )
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    spec = load_controller_spec(args.controller)  # the analysis' sampled loop and the trials'
    poses, dropped = task_poses(robot)
    with RunDir.create(f"workspace_map_{robot.name}", args.out) as run:
        t0 = time.perf_counter()
        print(f"{robot.name}: {len(poses)} poses of the task ({len(dropped)} dropped)")
        terms = [pose_terms(robot, dyn, p.q) for p in poses]
        wmap = workspace_map(
            poses, terms, lambda p, k: episode_loop_at(robot, p.q, k, controller=spec),
            m_grid=np.linspace(2.0, 60.0, args.n_m), b_grid=np.geomspace(20.0, 5000.0, args.n_b),
            progress=cli.progress(print),
        )  # fmt: skip
        doc = {"robot": robot.name, **wmap.to_dict(),
               "dropped": [{"label": lab, "reason": why} for lab, why in dropped]}  # fmt: skip
        if args.identify:
            labels = {p.label: p for p in poses}
            chosen = [poses[0], labels.get("hole y=+0.15", poses[-1]), wmap.worst_pose(0)]
            ids = identify_at_poses(robot, chosen[: args.identify],
                                    SweepConfig(workers=args.workers))  # fmt: skip
            doc["identification"] = [i.to_dict() for i in ids]
            for i in ids:
                print(f"T_i at {i.label}: " + ", ".join(
                    f"T{j} within {i.max_db[j]:.2f} dB / {i.max_deg[j]:.2f} deg of the "
                    "configured" for j in i.fits))  # fmt: skip
        if args.trial:
            doc["trial"] = pose_trials(robot, poses, wmap, spec)
        record = {"robot": robot.name, "joint_dynamics": robot.joint_dynamics,
                  "grid": {"n_m": args.n_m, "n_b": args.n_b}, "identify_poses": args.identify,
                  "trial": args.trial, "controller": spec,
                  "controller_file": toml_source(args.controller or "controller")}  # fmt: skip
        run.write_json("workspace_map.json", to_jsonable(with_provenance(doc, record)))
        plot_workspace(wmap, run.file("workspace_map.png"),
                       f"{robot.name}: the task's workspace ({len(poses)} poses)")  # fmt: skip
        el = time.perf_counter() - t0
        out = run.publish()
    cli.note_mujoco_warnings(run)
    for j, m in enumerate(wmap.masses):
        col = wmap.b_min[:, j]
        worst = wmap.worst_pose(j)
        print(
            f"m = {m:g} kg: robust b_min over the poses {np.nanmin(col):.0f}-"
            f"{np.nanmax(col):.0f} N*s/m, least favourable pose: {worst.label}"
        )
    over = wmap.b_min_over_task()
    print("robust at every pose (exact): b >= " + ", ".join(
        f"{b:.0f} at m = {m:g}" for m, b in zip(wmap.masses, over, strict=True)))  # fmt: skip
    every = wmap.b_min_everywhere()
    ok = np.isfinite(every)
    if ok.any():
        print("robust at every pose: b >= " + ", ".join(
            f"{b:.0f} at m = {m:.1f}" for m, b in zip(wmap.m_grid[ok], every[ok], strict=True)
            if m in (wmap.m_grid[ok][0], wmap.m_grid[ok][len(every[ok]) // 2],
                     wmap.m_grid[ok][-1])))  # fmt: skip
    for t in doc.get("trial", {}).get("trials", []):
        print(f"trial m = {t['m_kg']:g} kg, b = {t['b_N_s_per_m']:.0f} N*s/m at {t['pose']} "
              f"(robust b_min there {t['robust_b_min_N_s_per_m']:.0f}): depth "
              f"{t['depth_mm']:.2f} mm, A_V {t['A_V_mm_s']:.3f} mm/s, "
              f"stop: {t['safety_stop'] or '-'}")  # fmt: skip
    print(f"{len(poses)} poses in {el:.0f} s; wrote {out / 'workspace_map.json'}")
    return 0


def check_workers(args: argparse.Namespace) -> None:
    """--workers only with the sweeps they run (--identify)."""
    if args.workers and not args.identify:
        raise cli.UsageError("argument --workers: the sweeps' processes need --identify N > 0")


def check_files(args: argparse.Namespace) -> None:
    """The controller file, read without the simulator (after --workers)."""
    check_workers(args)
    load_controller_spec(args.controller)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

import numpy as np

from cobot_drill.analysis.workspace import plot_workspace, pose_terms, task_poses, workspace_map
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.experiments.session import run_set
from cobot_drill.experiments.trial import load_trial_config
from cobot_drill.identification.plant import episode_loop_at
from cobot_drill.identification.poses import identify_at_poses, robot_at_pose
from cobot_drill.identification.sweep import SweepConfig
from cobot_drill.model.robots import load_named_robot
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

if __name__ == "__main__":
    cli.run(main)
