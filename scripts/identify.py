"""Identify the simulated cobot: sine sweeps of the joints that move the tool along the drilling
axis (found from the Jacobian: 2, 4, 6 for the iiwa at θ_nom; --joints all: every joint) at a
pose (--pose: joint angles; default the robot's nominal one), 2/1 fits of T_i(s), and
G(s) = Σ k_i T_i(s) with its phase margin.

--robot picks an arm of scenarios/robots/ (iiwa7, panda). Writes DIR/identification.json and
Bode / root-locus figures into a new folder (default: a new folder under runs/; it appears only
once complete) and prints the fitted T_i beside the configured reference dynamics (for the iiwa,
the paper's T2, T4, T6), and per joint its bandwidth, its deviation from the paper's T_i or
(joints 1, 3, 5, 7) the MIMO analysis's stand-in, and where it comes from: measured from the
physics (an elastic arm such as iiwa7_physical) or imposed (the ideal arm's prefilter: the paper's,
or a stated stand-in assumption). With --rerun, also DIR/sweeps.rrd: every experiment's reference
and response over time (a second, identical simulation of the sweep).
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.errors import InputError
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.quantities import (
    MULTISINE_BELOW,
    N_ARM,
    SWEEP_AMPLITUDE,
    SWEEP_DEFAULTS,
    SWEEP_FREQUENCIES,
    SWEEP_FREQUENCY,
    SWEEP_PERIODS,
    check_sweep_band,
    check_sweep_joints,
    parse_pose,
)

# The simulator and the identification are imported at the end of this file, once the command
# line is checked (cli.answer_early): --help and bad input answer at once.

#: Sweep frequencies [Hz]: below 1 mHz one period is more than 1000 s of simulation.
FREQUENCY = cli.real(1e-3, SWEEP_FREQUENCY.hi, "Hz", hi_open=True)


def parse_joints(text: str) -> tuple[int, ...]:
    if text.strip() == "all":
        return tuple(range(1, N_ARM + 1))
    try:
        return tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise InputError(f"--joints {text!r}: give joint numbers like 2,4,6") from None


def build_parser() -> cli.Parser:
    d = SWEEP_DEFAULTS
    p = cli.Parser(__file__, __doc__)
    cli.add_robot_argument(p, f"arm: {', '.join(cli.robot_names())}", listed=False)
    p.add_argument(
        "--joints",
        type=cli.text("joint numbers"),
        default="auto",
        help="joint numbers, e.g. 2,4,6, 'all' (1..7), or 'auto': those with k_i != 0",
    )
    p.add_argument(
        "--amplitude-deg",
        type=SWEEP_AMPLITUDE,
        default=d["amplitude_deg"],
        help="excitation amplitude [deg]",
    )
    p.add_argument("--fmin", type=FREQUENCY, default=d["fmin"], help="lowest frequency [Hz]")
    p.add_argument("--fmax", type=FREQUENCY, default=d["fmax"], help="highest frequency [Hz]")
    p.add_argument(
        "--nfreq", type=SWEEP_FREQUENCIES, default=d["nfreq"], help="log-spaced frequencies"
    )
    p.add_argument(
        "--periods", type=SWEEP_PERIODS, default=d["periods"], help="measured periods per run"
    )
    p.add_argument(
        "--multisine-below-hz",
        type=MULTISINE_BELOW,
        default=d["multisine_below_hz"],
        help="measure lower frequencies in one multisine run, 0 = never",
    )
    p.add_argument("--workers", type=cli.workers(), default=d["workers"], help="processes")
    p.add_argument(
        "--pose",
        type=cli.text("joint angles"),
        default=None,
        help="the arm's joint angles: comma-separated [rad] or 'nom' (default: nominal)",
    )
    p.add_argument(
        "--dynamics",
        type=cli.scenario("joint-dynamics file"),
        default=None,
        help="joint-dynamics TOML (default: the robot definition's joint_dynamics)",
    )
    p.add_argument(
        "--mode",
        default="computed_torque",
        choices=["computed_torque", "pd"],
        help="JPC inner servo",
    )
    p.add_argument(
        "--out",
        type=cli.out_folder(),
        default=None,
        help="output folder, new or empty (default: a new folder under runs/)",
    )
    p.add_argument(
        "--rerun",
        action="store_true",
        help="also record every experiment's reference vs response to DIR/sweeps.rrd "
        "(re-simulates the sweep: about twice the run time)",
    )
    return p


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    check_sweep_band(a.fmin, a.fmax, options=True)  # in words of the options, also in process
    robot = load_named_robot(a.robot)
    pose = parse_pose(a.pose, robot.n_joints)
    q0 = robot.check_configuration(robot.q_nom if pose is None else np.array(pose))
    if a.joints == "auto":
        joints = Kinematics(robot).moving_joints(q0, robot.ref_site, robot.drilling_axis)
    else:
        joints = parse_joints(a.joints)
    cfg = SweepConfig(
        joints=joints,
        amplitude_deg=a.amplitude_deg,
        fmin=a.fmin,
        fmax=a.fmax,
        nfreq=a.nfreq,
        periods=a.periods,
        multisine_below_hz=a.multisine_below_hz,
        workers=a.workers,
    )
    dyn = load_joint_dynamics(a.dynamics or robot.joint_dynamics)
    budget = torque_budget(robot, q0)
    plan_experiments(cfg, q0, dyn, robot.q_lower, robot.q_upper, budget)  # before running
    with RunDir.create(f"identify_{robot.name}", a.out) as run:
        print(
            f"identifying joints {list(cfg.joints)} of {robot.name} at q0 = "
            f"{np.round(q0, 4).tolist()}"
        )
        ident = identify(robot, dyn, cfg, q0, mode=a.mode, progress=cli.progress(print))
        print(comparison_table(ident, dyn))
        print(origin_table(ident))
        print(f"{ident.sweep.sim_seconds:.0f} s simulated in {ident.sweep.wall_seconds:.1f} s wall")
        record = {"robot": robot.name, "q0_rad": q0, "sweep": cfg, "mode": a.mode,
                  "joint_dynamics": a.dynamics or robot.joint_dynamics}  # fmt: skip
        names = [path.name for path in write_outputs(ident, run.path, record)]
        rerun_note = ""
        if a.rerun:
            t0 = time.perf_counter()
            path, dev = record_sweep(
                ident.sweep,
                dyn,
                run.file("sweeps.rrd"),
                mode=a.mode,
                q_lower=robot.q_lower,
                q_upper=robot.q_upper,
                robot_name=robot.name,
                robot=robot,
            )
            size_mb, wall = path.stat().st_size / 1e6, time.perf_counter() - t0
            names.append(path.name)
            rerun_note = (
                f"({size_mb:.1f} MB, {wall:.1f} s; re-run H deviates from the measured by "
                f"{dev:.1e} relative)"
            )
        out = run.publish()
    cli.note_mujoco_warnings(run)
    for name in names:
        print(f"wrote {out / name}" + (f" {rerun_note}" if name == "sweeps.rrd" else ""))
    return 0


def check_robot(args: argparse.Namespace) -> None:
    """The robot's name, ``--joints`` (syntax, range, repeats), the band and ``--pose``, checked
    without the model layer."""
    cli.check_robot_name(args.robot, option="--robot")
    if args.joints != "auto":
        joints = parse_joints(args.joints)
        try:
            check_sweep_joints(joints)
        except InputError as exc:
            raise InputError(f"argument --joints: {exc}") from None
    check_sweep_band(args.fmin, args.fmax, options=True)
    parse_pose(args.pose)


if __name__ == "__main__":
    cli.answer_early(main, check_robot)

import numpy as np

from cobot_drill import Kinematics
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.identification import SweepConfig, comparison_table, identify, write_outputs
from cobot_drill.identification.report import origin_table
from cobot_drill.identification.sweep import plan_experiments, torque_budget
from cobot_drill.model.robots import load_named_robot
from cobot_drill.recording.sweep import record_sweep

if __name__ == "__main__":
    cli.run(main)
