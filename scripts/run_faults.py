"""Run fault scenarios (scenarios/faults/*.toml) as drilling trials and report what happened.

For every scenario and parameter set: completed or not, the safety layer's stop (reason, time),
the final depth, the largest 0.2 s RMS of the 3 Hz high-passed TCP velocity, whether every logged
value is finite, the injected event counts and a digest of the log (same seed, same digest).
Writes DIR/faults.json (DIR: a new folder under runs/ unless --out; it appears only once
complete). Exit status: 0 done, 2 bad input (one line on stderr, nothing written; also a
selection with no trial in it), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse

from cobot_drill.control.spec import load_controller_spec
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.provenance import with_provenance


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "scenario",
        nargs="*",
        type=cli.scenario("fault scenario", folder="faults"),
        help="scenario names or files (default: all)",
    )
    p.add_argument(
        "--only",
        type=cli.text("a set/pair label"),
        action="append",
        default=None,
        help="run only this set/pair label (repeatable)",
    )
    cli.add_controller_argument(p)
    p.add_argument(
        "--out", type=cli.out_folder(), default=None, help="output folder (default: under runs/)"
    )
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    names = args.scenario or [str(p) for p in cli.fault_scenario_files()]
    scenarios = []
    for n in names:
        with cli.about(cli.scenario_path(n, "faults")):
            scenarios.append(load_fault_scenario(n))
    labels = {sc.name: sc.labels() for sc in scenarios}
    only = tuple(args.only) if args.only else None
    if only is not None:
        cli.check_only_labels(only, labels)
    spec = load_controller_spec(args.controller)  # every scenario's trials run this controller
    robot = load_robot()
    with RunDir.create("faults", args.out) as run:
        reports = []
        for sc in scenarios:
            cli.checkpoint()  # a safe point between scenarios
            mine = None if only is None else tuple(x for x in only if x in labels[sc.name])
            trials = run_fault_scenario(robot, sc, mine, controller=spec)
            reports.append(scenario_report(sc, trials))
            for t in trials:
                stop = (
                    f"stop {t.safety_stop} at {t.stop_time:.2f} s" if t.safety_stop else "no stop"
                )
                print(
                    f"{sc.name:18s} {t.label:10s} completed={t.completed!s:5s} {stop:40s} "
                    f"depth {t.final_depth_mm:5.2f} mm  osc {t.max_osc_rms_mm_s:6.2f} mm/s  "
                    f"finite={t.finite} {t.digest}"
                )
        record = {
            "robot": robot.name,
            "scenario_files": names,
            "only": list(only or []),
            "controller": spec,
            "controller_file": toml_source(args.controller or "controller"),
        }
        path = run.write_json("faults.json", with_provenance({"scenarios": reports}, record))
        out = run.publish()
    cli.note_mujoco_warnings(run)
    print(f"wrote {out / path.name}")
    return 0


def check_files(args: argparse.Namespace) -> None:
    """The controller file and ``--only`` (the scenarios' trial labels, read with tomllib),
    without the simulator; a malformed scenario is left to its loader."""
    load_controller_spec(args.controller)
    if not args.only:
        return
    labels = {}
    for n in args.scenario or [str(p) for p in cli.fault_scenario_files()]:
        path = cli.scenario_path(n, "faults")
        with cli.about(path):
            labs = cli.fault_scenario_labels(path)
        if labs is None:
            return
        labels[path.stem] = labs
    cli.check_only_labels(args.only, labels)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill import load_robot
from cobot_drill.config import toml_source
from cobot_drill.validation.scenarios import (
    load_fault_scenario,
    run_fault_scenario,
    scenario_report,
)

if __name__ == "__main__":
    cli.run(main)
