"""Every Cartesian direction: the robust b_min of the coupled (MIMO) admittance loop per axis.

K(s) = J T(s) J† (the paper's eq. VKVref) at θ_nom as a 6×6 system; the admittance along one
direction (x, y, z, the face and body diagonals; the others held stiff) or along every axis
(M = m I, B = b I); the hand isotropic (the corners of --config's bounds), the board stiff along
the drilling axis (--keq), --k-tangential across (default 0: the bit sliding). For --robot as
simulated (ideal joints: K at the bit tip from the JPC's T_i; physical joints, e.g.
iiwa7_physical: K = J T(s) J† with T(s) the arm model's coupled 7×7 commanded → reported joints;
both: the hand and board loading the multibody model of stability_map.py's --plant sim in 3-D,
its 1 kHz JPC tick map in the sampled loop) and for the paper's T_i (joints 1, 3, 5, 7:
the nearest joint of the same drive; continuous, rigid): per axis the robust b_min at each mass,
with K full and with its off-diagonal entries dropped (the coupling's share), the worst direction,
and the one-axis analysis at the same masses (the x entry must agree within 1 %).
Writes DIR/cartesian_map.json and DIR/cartesian_map.png (DIR: a new folder under runs/ unless
--out; it appears only once complete). Exit status: 0 done, 2 bad input (one line on stderr,
nothing written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import dataclasses

from cobot_drill.analysis.settings import load_analysis_config
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir, to_jsonable
from cobot_drill.run.provenance import with_provenance
from cobot_drill.run.quantities import (
    ADMITTANCE_MASS,
    CARTESIAN_MASSES,
    STIFFNESS,
    TANGENTIAL_STIFFNESS,
)

#: Masses [kg] the console summary quotes (when on the grid).
QUOTED_MASSES = (20.0, 50.0)


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    cli.add_robot_argument(
        p, f"arm with the drilling scene: {', '.join(cli.robot_names())}", listed=False
    )
    p.add_argument("--keq", type=STIFFNESS, default=17000.0, help="k_eq along the normal [N/m]")
    p.add_argument(
        "--k-tangential",
        type=TANGENTIAL_STIFFNESS,
        default=0.0,
        help="the board's stiffness across its normal beyond the hand's [N/m]",
    )
    p.add_argument("--m-max", type=ADMITTANCE_MASS, default=60.0, help="largest mass [kg]")
    p.add_argument(
        "--n-m", type=CARTESIAN_MASSES, default=12, help="masses m_max·k/n_m, k = 1 .. n_m"
    )
    p.add_argument(
        "--plants",
        type=cli.text("plants", ("both", "sim", "paper")),
        default="both",
        help="the robot as simulated, the paper's T_i, or both",
    )
    p.add_argument(
        "--config",
        default=None,
        help="analysis settings (the human bounds): a name of scenarios/ or your own file "
        "(default analysis)",
    )
    cli.add_controller_argument(p)
    p.add_argument("--out", type=cli.out_folder(), default=None, help="output folder (new)")
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    config = load_analysis_config(args.config, controller=args.controller)
    check_drilling_robot(args.robot)  # K at the bit tip: the drilling tool and scene
    robot = load_named_robot(args.robot)
    bounds = config.bounds
    corners = corners_from_bounds(bounds)
    masses = [args.m_max * k / args.n_m for k in range(1, args.n_m + 1)]
    k_e = scenario_k_e(args.keq, bounds.k_h_max)
    loops = []
    physical = robot.joint_physics is not None and not robot.joint_physics.ideal
    if args.plants in ("both", "sim"):
        sim = SimAnalysis(robot, config.controller, configured_plant(robot, load_joint_dynamics(
            robot.joint_dynamics), site=robot.tcp_site))  # fmt: skip
        one_axis = loop_models(sim, config, config.discrete, args.keq)["sampled"]
        mimo = sim_mimo_loop(
            robot,
            config.controller,
            k_e,
            bounds.k_h_max,
            args.k_tangential,
            delay_samples=config.sampled.delay_samples,
        )
        loops.append(("sim", mimo, one_axis))
    if args.plants in ("both", "paper"):
        mimo = paper_mimo_loop(robot, config.controller, bounds.k_h_max, args.k_tangential)
        loops.append(("paper", mimo, paper_loop(config.controller)))
    with RunDir.create("cartesian_map", args.out) as run:
        maps = {}
        doc: dict = {"plants": {}}
        for key, mimo, one_axis in loops:
            cmap = cartesian_map(mimo, one_axis, masses, corners, args.keq,
                                 progress=cli.progress(print))  # fmt: skip
            maps[key] = cmap
            arm = mimo.arm
            doc["plants"][key] = {
                **cmap.to_dict(), "K": mimo.plant.record(),
                "environment": dataclasses.asdict(mimo.env),
                "arm_terms": {"m_tool_kg": arm.m_tool_kg, "mobility_per_kg": arm.mobility,
                              "kp": arm.kp, "kd": arm.kd},
                "sampling": mimo.sampling and dataclasses.asdict(mimo.sampling),
                "filter": dataclasses.asdict(mimo.filt),
                "one_axis_model": getattr(one_axis, "label", ""),
            }  # fmt: skip
        doc["assumptions"] = {
            "sim_joints": "measured: the physical arm model's coupled T(s) (commanded → reported "
            "joints; the hand and the board load the multibody model)" if physical else
            "configured: the JPC's prefilter T_i (joint_dynamics: the paper's T2, T4, T6; T1, "
            "T3, T5, T7 the file's stated assumptions)",
            "stand_ins": {str(k): v for k, v in PAPER_STAND_INS.items()},
            "stand_ins_why": "the nearest identified joint with the same drive (iiwa 7 R800 rated "
            "torques 176/176/110/110/110/40/40 N·m, KUKA data sheet)",
            "hand": "isotropic: m_h I, b_h I at the corners of the bounds, k_h I",
            "board": "k_eq − k_h along the drilling axis in series with the contact",
            "tangential_N_per_m": args.k_tangential,
            "tangential_why": "sliding Coulomb friction adds no small-signal stiffness or damping",
        }  # fmt: skip
        record = {"robot": robot.name, "k_eq_N_per_m": args.keq, "masses_kg": masses,
                  "bounds": bounds, "controller": config.controller, "plants": args.plants,
                  "k_tangential_N_per_m": args.k_tangential}  # fmt: skip
        run.write_json("cartesian_map.json", to_jsonable(with_provenance(doc, record)))
        plot_cartesian(list(maps.values()), run.file("cartesian_map.png"),
                       f"Robust b_min per direction, k_eq = {args.keq:g} N/m along x, "
                       f"{args.k_tangential:g} N/m tangential")  # fmt: skip
        out = run.publish()
    for key, cmap in maps.items():
        print(summary(key, cmap))
    print(f"wrote {out / 'cartesian_map.json'}")
    return 0


def summary(key: str, cmap) -> str:
    """The console lines of one plant: per quoted mass b_min per axis, worst, coupling."""
    lines = [f"{key}: {cmap.label}"]
    worst = cmap.worst()
    for j, m in enumerate(cmap.masses):
        if not any(abs(m - q) < 1e-9 for q in QUOTED_MASSES):
            continue
        axes = ", ".join(f"{n} {cmap.b_min[n][j]:.1f}" for n in ("x", "y", "z", "isotropic"))
        share = ", ".join(f"{n} {100 * cmap.coupling_share(n)[j]:+.2f} %"
                          for n in cmap.b_min_diagonal)  # fmt: skip
        lines.append(f"  m = {m:g} kg: b_min [N*s/m] {axes}; worst direction {worst[j]}; "
                     f"coupling's share {share}")  # fmt: skip
    dev = cmap.x_against_one_axis()
    lines.append(f"  x against the one-axis analysis: max |Δ| {100 * abs(dev).max():.3f} % over "
                 f"{cmap.masses.size} masses")  # fmt: skip
    return "\n".join(lines)


def check_files(args: argparse.Namespace) -> None:
    """The robot's name, the analysis settings and the controller, read without the simulator."""
    cli.check_robot_name(args.robot, option="--robot")
    load_analysis_config(args.config, controller=args.controller)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill.analysis.loop import corners_from_bounds
from cobot_drill.analysis.mimo import PAPER_STAND_INS
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.identification.plant import configured_plant, paper_loop
from cobot_drill.model.robots import check_drilling_robot, load_named_robot
from cobot_drill.report.cartesian import (
    cartesian_map,
    paper_mimo_loop,
    plot_cartesian,
    sim_mimo_loop,
)
from cobot_drill.report.maps import SimAnalysis, loop_models, scenario_k_e

if __name__ == "__main__":
    cli.run(main)
