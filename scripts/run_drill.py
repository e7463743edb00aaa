"""Collaborative drilling trials with the paper's admittance controller on the simulated iiwa 7.

Runs --reps trials (driving + penetration + withdrawal) of a parameter set of the paper's Table 1
(--set I|II|III, from scenarios/paper_sets.toml) or of any pair --m/--b, in the scenario given by
--human, --trial, --material, --controller and --robot (each a name of scenarios/ or your own
file, with or without .toml; a material also FILE:NAME). --task guide: the operator guides the
drill in 3-D from a start pose to the hole (--guide, scenarios/guide.toml; the admittance on every
axis, M = m I, B = b I), then drills it; --tilt turns the board about the vertical (either task).

Before the trials it prints the prediction at the scenario's own equivalent impedance (k_eq =
k_e + k_h from the material and the operator, m_eq = m_h, b_eq = b_h + b_e): continuous and
sampled (the controller's rate) with the robot's G, and the robot as simulated, each for this
operator, robustly over the operator bounds of the analysis settings (--config) and as the
worst-case gain margin; a warning if the scenario lies outside those bounds. After the trials,
one line says whether what the trials showed contradicts a prediction.

Writes summary.json (the metrics in SI units, the prediction, the resolved configuration and
provenance), the time series (trial_XX.npz), figures and one Rerun recording per trial
(trial_XX.rrd: 3D scene, signals, the paper's AR display, events; --no-rerun skips them, --spawn
opens the viewer; --video also renders trial_XX.mp4, which needs the 'video' extra) into a new
folder (default under runs/), which appears only once complete.

Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 the run failed,
130 interrupted (the incomplete folder removed).
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import dataclasses
import importlib.util
import time

from cobot_drill.analysis.settings import load_analysis_config
from cobot_drill.config import defaults_taken, toml_source
from cobot_drill.control.parameter_sets import get_set
from cobot_drill.control.spec import load_controller_spec
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.provenance import lock_warning

# The simulator, the analysis and the plotting stack are imported at the end of this file, once
# the command line is checked (cli.answer_early): --help and bad input answer at once.

#: The trials' video: frames per second; default frame size [px].
VIDEO_FPS = 30.0
VIDEO_SIZE = (1280, 720)


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "--set",
        dest="set_name",
        type=cli.text("a set name"),
        help="parameter set of the paper: I, II or III",
    )
    p.add_argument("--m", type=cli.ADMITTANCE_MASS, help="admittance mass [kg] (instead of --set)")
    p.add_argument(
        "--b", type=cli.ADMITTANCE_DAMPING, help="admittance damping [N*s/m] (instead of --set)"
    )
    p.add_argument(
        "--task", type=cli.text("a task", ("drill", "guide")), default="drill",
        help="drill: the paper's task (along the drilling axis); guide: hand guiding in 3-D from "
             "a start pose to the hole, then drilling",
    )  # fmt: skip
    p.add_argument(
        "--guide", type=cli.scenario("guide file"), default=None,
        help="the guide task's start pose and lateral tremor: a name of scenarios/ or your own "
             "file (default: guide; needs --task guide)",
    )  # fmt: skip
    p.add_argument(
        "--tilt", type=cli.BOARD_TILT, default=None,
        help="the board turned about the vertical through the hole [deg] (default: the trial "
             "settings' board_tilt_deg, 0)",
    )  # fmt: skip
    p.add_argument("--reps", type=cli.integer(1, 100), default=4, help="trials")
    p.add_argument("--seed", type=cli.seed(), default=0, help="random seed")
    p.add_argument(
        "--out", type=cli.out_folder(), help="output folder (default: a new one under runs/)"
    )
    p.add_argument(
        "--human",
        type=cli.scenario("human scenario"),
        default="human",
        help="the operator: a name of scenarios/ or your own file ([human], [release])",
    )
    p.add_argument(
        "--trial",
        type=cli.scenario("trial scenario"),
        default="trial",
        help="trial settings and safety limits: a name of scenarios/ or your own file",
    )
    p.add_argument(
        "--material",
        type=cli.material(),
        help="the workpiece (default: the trial settings' material)",
    )
    p.add_argument(
        "--controller",
        type=cli.scenario("controller file"),
        default="controller",
        help="the controller specification (rate, force filter H, discretisation of Y) the "
        "trials, the prediction and the analysis share: a name of scenarios/ or your own file",
    )
    p.add_argument(
        "--config",
        type=cli.scenario("analysis settings file"),
        default="analysis",
        help="analysis settings of the prediction (bounds, cost): a name of scenarios/ or your "
        "own file",
    )
    cli.add_robot_argument(p, "the arm (scenarios/robots/; one with the drilling scene)")
    p.add_argument(
        "--keq",
        type=cli.STIFFNESS,
        default=None,
        help="what-if k_eq of the prediction [N/m] (default: the scenario's k_e + k_h)",
    )
    p.add_argument(
        "--schedule", type=cli.scenario("schedule file", "schedules"), default=None,
        help="a variable admittance instead of one pair ([schedule] with its modes, e.g. "
             "transparent_robust of scenarios/schedules/, or your own file): its switching is "
             "checked on the robot as simulated before the trials",
    )  # fmt: skip
    rec = p.add_mutually_exclusive_group()
    rec.add_argument("--no-rerun", action="store_true", help="do not write trial_XX.rrd")
    rec.add_argument("--spawn", action="store_true", help="open the Rerun viewer at the end")
    p.add_argument(
        "--video",
        action="store_true",
        help=f"also render each trial as trial_XX.mp4 ({VIDEO_FPS:g} fps; needs the 'video' "
        "extra: pip install -e '.[video]')",
    )
    p.add_argument(
        "--video-size",
        type=cli.vector(
            ("width", cli.real(64, 3840, "px")),
            ("height", cli.real(64, 2160, "px")),
            example="1280,720",
            what="video size",
        ),
        default=None,
        help=f"frame size W,H of --video [px], multiples of 16 (default "
        f"{VIDEO_SIZE[0]},{VIDEO_SIZE[1]})",
    )
    return p


def _video_size(a: argparse.Namespace) -> tuple[int, int]:
    if a.video_size is None:
        return VIDEO_SIZE
    if not a.video:
        raise cli.UsageError("--video-size needs --video")
    w, h = a.video_size
    if w != int(w) or h != int(h) or int(w) % 16 or int(h) % 16:
        raise cli.UsageError(f"--video-size {w:g},{h:g}: width and height must be multiples of 16")
    return int(w), int(h)


def _check_video_extra() -> None:
    missing = [m for m in ("imageio", "imageio_ffmpeg") if importlib.util.find_spec(m) is None]
    if missing:
        raise cli.UsageError(
            f"--video needs the 'video' extra ({', '.join(missing)} missing): "
            "pip install -e '.[video]'"
        )


def check_pair_options(a: argparse.Namespace) -> None:
    """One way of giving the pair: --set, both --m and --b, or --schedule alone; --guide and
    --task guide together, a schedule not in it."""
    if a.guide is not None and a.task != "guide":
        raise cli.UsageError("--guide needs --task guide")
    if a.schedule is not None and a.task == "guide":
        raise cli.UsageError("--schedule acts along the drilling axis: not with --task guide")
    if a.schedule is not None and (a.set_name is not None or a.m is not None or a.b is not None):
        raise cli.UsageError("give --schedule without --set/--m/--b (its modes are the pairs)")
    if a.set_name is not None and (a.m is not None or a.b is not None):
        raise cli.UsageError("give either --set or --m/--b, not both")
    if a.schedule is None and a.set_name is None and (a.m is None or a.b is None):
        raise cli.UsageError("give --set I|II|III or both --m and --b")


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    check_pair_options(a)
    schedule = None
    if a.schedule is not None:
        schedule = load_schedule(cli.scenario_path(a.schedule, "schedules"))
        # The prediction is for the mode in contact, where stability is at stake: the
        # penetration phase's (phase rule) or the highest force's (force rule).
        by_name = {md.name: md for md in schedule.modes}
        contact = (by_name[schedule.phase_modes[1]] if schedule.rule == "phase"
                   else schedule.modes[-1])  # fmt: skip
        a.m, a.b = contact.m_kg, contact.b_N_s_per_m
    if a.set_name is not None:
        s = get_set(a.set_name)
        name, m, b = s.name, s.m, s.b
    else:
        name, m, b = ("schedule" if schedule else "custom"), a.m, a.b
    video_size = _video_size(a)
    if a.video:
        _check_video_extra()
    admittance = AdmittancePair(m=m, b=b)
    material, human, config, spec, robot = resolve_inputs(
        a.material, a.human, a.trial, a.controller, a.robot
    )
    if a.tilt is not None:
        config = dataclasses.replace(config, board_tilt_deg=a.tilt)
    guide = None if a.task != "guide" else load_guide_config(a.guide or "guide")
    if guide is not None or config.board_tilt_deg:  # before any work: reachable, no own frame
        geometry = task_geometry(Kinematics(robot), config.board_tilt_deg, guide)[2]
        task_controller(spec, geometry.frame, guide is not None)
    analysis = load_analysis_config(a.config, controller=spec)
    switching = None if schedule is None else check_schedule_on(robot, schedule, spec)
    actual = scenario_of(human, material)
    scenario = actual
    if a.keq is not None:
        if a.keq <= human.k_h:
            raise cli.UsageError(
                f"--keq {a.keq:g} N/m must exceed the operator's k_h = {human.k_h:g} N/m"
            )
        scenario = dataclasses.replace(actual, k_e=a.keq - human.k_h)

    def predicted(sc):
        models = scenario_models(robot, spec, sc.k_e, human.k_h, analysis.sampled.delay_samples)
        return predict_scenario(m, b, sc, models, analysis, bounds_source=toml_source(a.config),
                                cost_plant=cost_plant)  # fmt: skip

    cost_plant = scenario_cost_plant(robot, spec)

    prediction = predicted(scenario)
    # The trials run the actual scenario: a what-if k_eq is never held against them.
    for_trials = prediction if a.keq is None else predicted(actual)
    defaults = defaults_taken(HumanParams, a.human or "human", "human")
    files = {
        "human": toml_source(a.human),
        "trial": toml_source(a.trial),
        "material": a.material or config.material,
        "controller": toml_source(a.controller),
        "analysis": toml_source(a.config),
        "robot": a.robot,
        "schedule": None
        if a.schedule is None
        else toml_source(cli.scenario_path(a.schedule, "schedules")),
        "guide": None if guide is None else toml_source(a.guide or "guide"),
    }
    with RunDir.create(f"drill_{name}", a.out) as run:
        if (note := lock_warning()) is not None:
            print(note)
        if switching is not None:
            modes = ", ".join(f"{md.name} ({md.m_kg:g} kg, {md.b_N_s_per_m:g} N·s/m)"
                              for md in schedule.modes)  # fmt: skip
            dwell = (f"dwell time >= {switching.dwell_required_s:.3g} s" if
                     switching.dwell_required_s > 0 else "any switching")  # fmt: skip
            print(f"schedule ({schedule.rule} rule): {modes}; switching checked stable on the "
                  f"robot as simulated over the uncertainty box ({dwell}); the prediction below "
                  "is for its mode in contact")  # fmt: skip
        for line in prediction.lines():
            print(line)
        if a.keq is not None:
            print(f"  (--keq: a what-if; the trials' scenario has k_eq = "
                  f"{material.k_e + human.k_h:g} N/m)")  # fmt: skip
        if guide is not None or config.board_tilt_deg:
            print(guide_note(guide, config.board_tilt_deg, files["guide"]))
        mimo = None
        if guide is not None:
            M, B = guide.admittance(m, b)
            mimo = guide_prediction(robot, analysis, actual, M, B, config.board_tilt_deg)
        if mimo is not None:
            print(mimo)
        print(
            f"running {a.reps} trial(s) of set {name} (seed {a.seed}; {material.name}; operator "
            f"{files['human']}; controller at {spec.admittance_rate_hz:g} Hz with H at "
            f"{spec.filter_cutoff_hz:g} Hz (order {spec.filter_order}), Y {spec.admittance_method}"
            f", references {spec.reference_mode}, from {files['controller']}) -> {run.final}"
        )
        if defaults:
            shown = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                              for k, v in defaults.items())  # fmt: skip
            print(f"operator file leaves out (defaults taken): {shown}")
        recorder = None if a.no_rerun else SetRecorder(run.path, name, a.seed)
        videos: list[str] = []
        video_s = [0.0]

        def on_trial(trial, rep, outcome) -> None:
            if recorder is not None:
                recorder(trial, rep, outcome)
            if a.video:
                t0 = time.perf_counter()
                path = run.path / f"trial_{rep:02d}.mp4"
                render_video(TrialScene.of(trial), outcome, path, fps=VIDEO_FPS, size=video_size)
                videos.append(path.name)
                video_s[0] += time.perf_counter() - t0

        t0 = time.perf_counter()
        result = run_set(
            robot, name, admittance, human, material, config, a.reps, a.seed,
            cli.progress(print), on_trial, spec, schedule, guide,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        check = prediction_vs_trials(for_trials, result)
        if a.keq is not None:
            check += f" (the prediction at the trials' own k_eq = {actual.k_eq:g} N/m)"
        video_rec = None
        if a.video:
            video_rec = {"files": videos, "fps": VIDEO_FPS, "size_px": list(video_size),
                         "wall_time_s": video_s[0]}  # fmt: skip
        write_set(
            result,
            run.path,
            extra={
                "prediction": prediction.to_dict(),
                "prediction_vs_trials": check,
                "prediction_mimo": None if mimo is None else mimo.strip(),
                "prediction_at_the_trials_k_eq": None if a.keq is None else for_trials.to_dict(),
                "wall_time_s": wall,
                "recording_wall_time_s": recorder.seconds if recorder else None,
                "videos": video_rec,
            },
            configuration={
                "files": files,
                "operator_defaults_taken": defaults,
                "analysis": analysis,
                "keq_what_if_N_per_m": a.keq,
                "schedule": schedule,
            },
        )
        print(format_table(result))
        print(check)
        if recorder is not None:
            size = sum(p.stat().st_size for p in recorder.paths) / 1e6
            share = 100 * recorder.seconds / (wall - recorder.seconds - video_s[0])
            print(
                f"recorded {len(recorder.paths)} trial(s) (trial_XX.rrd, {size:.1f} MB) in "
                f"{recorder.seconds:.2f} s ({share:.1f} % of the trials' run time)"
            )
        if a.video:
            print(f"rendered {len(videos)} video(s) (trial_XX.mp4) in {video_s[0]:.1f} s")
        out = run.publish()
    cli.note_mujoco_warnings(run)
    print(f"wrote {out} ({wall:.1f} s)")
    if recorder is not None and a.spawn:
        open_viewer([out / p.name for p in recorder.paths])
    return 0


def guide_note(guide, tilt_deg: float, source: str | None) -> str:
    """What the trials do beyond the paper's task, and what the prediction above is for."""
    board = f"the board turned {tilt_deg:g} deg about the vertical" if tilt_deg else "the board"
    if guide is None:
        return (f"task: drill {board} along its normal (the admittance along it, the other axes "
                "held); the prediction above is along base x at theta_nom")  # fmt: skip
    (a, b), back = guide.start_lateral_m, guide.start_back_m
    across = "M = m I, B = b I on all three axes"
    if guide.lateral_pair:
        across = "across it m = {:g} kg, b = {:g} N·s/m".format(*guide.lateral_pair)
    return (
        f"task: guide ({source}): the tip from {back * 1e3:g} mm behind the hole and "
        f"{a * 1e3:g}, {b * 1e3:g} mm across, to the hole of {board}, then drilling; {across} "
        "(the prediction above is along base x only; every axis: cartesian_map.py)"
    )


def check_files(a: argparse.Namespace) -> None:
    """The input files read without the simulator: controller, analysis settings, set, material
    (after the pair's and the video's options)."""
    check_pair_options(a)
    _video_size(a)
    if a.video:
        _check_video_extra()
    load_analysis_config(a.config, controller=load_controller_spec(a.controller))
    if a.set_name is not None and a.m is None and a.b is None and a.schedule is None:
        get_set(a.set_name)
    if a.material is not None:
        cli.material_table(a.material)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill.analysis.assess import predict_scenario
from cobot_drill.analysis.switching import load_schedule
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.experiments.api import resolve_inputs
from cobot_drill.experiments.guide import load_guide_config, task_controller, task_geometry
from cobot_drill.experiments.session import run_set
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.recording import SetRecorder, TrialScene, open_viewer
from cobot_drill.recording.video import render_video
from cobot_drill.report.cartesian import guide_prediction
from cobot_drill.report.maps import scenario_cost_plant, scenario_models, scenario_of
from cobot_drill.report.sets import format_table, prediction_vs_trials, write_set
from cobot_drill.validation.schedule import check_schedule_on
from cobot_drill.world.human import HumanParams

if __name__ == "__main__":
    cli.run(main)
