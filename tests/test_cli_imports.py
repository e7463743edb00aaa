"""The command line answers before the heavy imports: ``--help`` and bad input of each script end
without loading the simulator, the multibody library, SciPy's signal processing, python-control
or Matplotlib (the modules are read from ``sys.modules``, not timed; the time itself is measured
by ``scripts/bench_cli.py``).

One interpreter runs every script's cases (:data:`_DRIVER`: each script in a process forked from
it, each command line as ``__main__``): ``--help``, an unknown option, a bad value of every option
whose converter refuses one (``nan``), and the cases of :data:`_CASES`. Two command lines also run
as programs of their own, under ``python -X importtime`` (issue 25: ``run_drill.py --seed -1``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
#: Modules a rejected or --help command line must not import.
HEAVY = ("mujoco", "pinocchio", "matplotlib", "control", "scipy.signal", "numpy", "numba")

#: Every script: its options are all checked before its heavy imports.
LIGHT = [
    "bench_boundary.py", "bench_cli.py", "bench_empirical.py", "bench_identify.py",
    "bench_maps.py", "bench_trial.py", "bench_trials_batch.py", "calibrate_arm.py",
    "cartesian_map.py",
    "compare_sets.py",
    "design_admittance.py", "empirical_map.py", "findings_robustness.py", "identify.py",
    "reproduce_paper.py", "run_drill.py", "run_faults.py", "show_model.py", "snapshot.py",
    "stability_map.py", "transparency_map.py", "validate_poles.py", "workspace_map.py",
]  # fmt: skip
#: Arguments a script requires (before an unknown option is the error argparse reports).
_REQUIRED = {"snapshot.py": ["x.rrd", "--at", "1", "--out", "shots"]}

_BAD_ANALYSIS = "[bounds]\nbogus = 1.0\n"
_BAD_CONTROLLER = "[controller]\nadmittance_rate_hz = 5.0\n"
_TWO_MATERIALS = "[a]\nk_e = 1e4\n[b]\nk_e = 2e4\n"
_INPUTS = ("an.toml", "ctl.toml", "mats.toml")
_UNKNOWN_MATERIAL = (
    ["--material", "nope"],
    "materials.toml: unknown material 'nope'; valid: strand_board",
)
_OUTSIDE = "is outside the allowed range"
_UNKNOWN_ROBOT = (["--robot", "ur5"], "argument --robot: unknown robot 'ur5'; valid robots: iiwa7")
#: Per script: (argv, what the one line says) beyond --help, an unknown option and ``nan``s.
_CASES: dict[str, list[tuple[list[str], str]]] = {
    "run_drill.py": [
        (["--seed", "-1"], "argument --seed: -1 is outside the allowed range"),
        (["--m", "1e5", "--b", "900"], "[0.01, 1000] kg"),
        (["--set", "IV"], "unknown parameter set 'IV'"),
        (["--human", "nope"], "human scenario not found"),
        (["--set", "II", "--config", "an.toml"], "an.toml: [bounds]: unknown key"),
        (["--set", "II", "--controller", "ctl.toml"], "admittance_rate_hz = 5.0"),
        ([], "give --set I|II|III or both --m and --b"),
        (["--m", "20"], "give --set I|II|III or both --m and --b"),
        (["--set", "II", "--b", "900"], "give either --set or --m/--b, not both"),
        (["--set", "II", "--video-size", "640,480"], "--video-size needs --video"),
        (["--set", "II", *_UNKNOWN_MATERIAL[0]], _UNKNOWN_MATERIAL[1]),
        (
            ["--set", "II", "--material", "mats.toml:c"],
            "mats.toml: unknown material 'c'; valid: a, b",
        ),
        (
            ["--set", "II", "--material", "./mats.toml"],
            "holds 2 materials (a, b); name one as ./mats",
        ),
    ],
    "compare_sets.py": [
        (["--config", "an.toml"], "an.toml: [bounds]: unknown key 'bogus'"),
        _UNKNOWN_MATERIAL,
    ],
    "cartesian_map.py": [
        (["--n-m", "1"], "argument --n-m: 1 is outside"),
        (["--k-tangential", "-1"], "argument --k-tangential: -1 is outside"),
        (["--plants", "both,sim"], "argument --plants"),
        (["--config", "an.toml"], "an.toml: [bounds]: unknown key 'bogus'"),
        (["--controller", "ctl.toml"], f"{_OUTSIDE} [10"),
    ],
    "stability_map.py": [
        (["--n-m", "1"], "argument --n-m: 1 is outside"),
        (["--controller", "ctl.toml"], f"{_OUTSIDE} [10"),
        (["--discrete", "--fs", "300"], "argument --fs: 300 Hz is not 1000 Hz divided"),
        _UNKNOWN_ROBOT,
    ],
    "transparency_map.py": [(["--config", "an.toml"], "unknown key 'bogus'"), _UNKNOWN_ROBOT],
    "show_model.py": [(["--robot", ""], "argument --robot"), _UNKNOWN_ROBOT],
    "calibrate_arm.py": [(["--evaluations", "0"], f"argument --evaluations: 0 {_OUTSIDE}")],
    "run_faults.py": [
        (["--controller", "ctl.toml"], f"{_OUTSIDE} [10"),
        (
            ["--only", "nope"],
            "--only 'nope' names no trial of the scenarios; valid: I, II, III, m50",
        ),
        (["--only", "m50_b780"], "--only m50_b780 selects no trial of scenario command_jitter"),
    ],
    "validate_poles.py": [(["--controller", "ctl.toml"], f"{_OUTSIDE} [10")],
    "workspace_map.py": [
        (["--controller", "ctl.toml"], f"{_OUTSIDE} [10"),
        (["--workers", "2"], "argument --workers: the sweeps' processes need --identify N > 0"),
    ],
    "findings_robustness.py": [
        (["--controller", "ctl.toml"], _OUTSIDE),
        (["--only", "nope"], "unknown variant 'nope'; valid: default, push_25N, push_50N"),
    ],
    "identify.py": [
        (["--fmin", "0.0001"], f"argument --fmin: 0.0001 {_OUTSIDE} [0.001, 500) Hz"),
        (["--amplitude-deg", "0"], f"{_OUTSIDE} (0, 90] deg"),
        (["--nfreq", "3"], "argument --nfreq: 3 is outside the allowed range: an integer in [4,"),
        (["--periods", "1"], "argument --periods: 1 is outside"),
        (["--multisine-below-hz", "500"], f"{_OUTSIDE} [0, 500) Hz"),
        (["--joints", "a,b"], "--joints 'a,b': give joint numbers like 2,4,6"),
        (["--joints", "2,9"], "argument --joints: unknown joint(s) [9]; valid joints: 1..7"),
        (["--joints", "2,2"], "joints [2, 2] repeat a joint"),
        (["--fmin", "5", "--fmax", "1"], "--fmin 5 Hz must be below --fmax 1 Hz"),
        (["--pose", "0.1,0.2"], "--pose '0.1,0.2': give 7 comma-separated joint angles [rad]"),
        (["--pose", "a,b,c,d,e,f,g"], "give 7 comma-separated joint angles"),
        _UNKNOWN_ROBOT,
    ],
    "empirical_map.py": [
        (["--duration", "4"], f"argument --duration: 4 {_OUTSIDE} [6.02, 120] s"),
        (["--preload", "300"], f"{_OUTSIDE} [0, 200] N"),
        (["--latency-ms", "500"], "argument --latency-ms: 500 is outside"),
        (["--m-min", "50", "--m-max", "10"], "--m-min 50 kg must be below --m-max 10 kg"),
        (["--robot", "ur5"], "argument --robot: 'ur5' is not one of"),
        (["--controller", "ctl.toml"], f"{_OUTSIDE} [10"),
        (["--config", "an.toml"], "unknown key 'bogus'"),
    ],
    "bench_empirical.py": [(["--duration", "3"], f"{_OUTSIDE} [6.02, 120] s")],
    "design_admittance.py": [
        (["--margin", "40"], f"argument --margin: 40 {_OUTSIDE} [0, 40) dB"),
        (["--margin", "IV"], "'IV' is not a parameter set; valid: I, II, III"),
        (["--drive-margin", "-1"], "argument --drive-margin: -1 is outside"),
        (["--controller", "ctl.toml"], f"{_OUTSIDE} [10"),
        (["--k-eq-min", "20000"], "k_eq_max = 17000.0 must be >= k_eq_min = 20000.0"),
        (["--rate", "300"], "admittance_rate_hz = 300 Hz must divide"),
    ],
    "bench_trial.py": [
        (["--set", "IV"], "unknown parameter set 'IV'"),
        (["--repeat", "0"], "argument --repeat: 0 is outside"),
    ],
    "bench_trials_batch.py": [
        (["--set", "IV"], "unknown parameter set 'IV'"),
        (["--batches", "1,0"], "argument --batches: batch sizes must be 1 .. 128"),
        (["--batches", "8,x"], "is not a comma-separated list of integers"),
        (["--repeat", "0"], "argument --repeat: 0 is outside"),
    ],
    "snapshot.py": [
        (["x.rrd", "--at", "1", "--out", "o", "--window", "50x50"], "outside 100..8000 px"),
        (["x.rrd", "--at", "1", "--out", "o", "--window", "big"], "expected WIDTHxHEIGHT"),
        (["x.rrd", "--out", "o"], "required: --at"),
        (["x.rrd", "--at", "1", "--out", "o"], "x.rrd: no such recording file"),
        (["x.rrd", "--at", "1", "--out", "."], "--out . already exists; choose a new folder"),
    ],
}

#: Runs the scripts' command lines (JSON on stdin: per script its path, working folder, required
#: arguments and cases) in one interpreter, each script in a process forked from it (its own
#: ``sys.modules``), each command line as ``__main__``; prints per command line its status, stderr
#: lines and the heavy modules loaded after it. It never runs a script's work: ``cli.run`` is
#: replaced (a command line that gets there: status "ran"). Before the cases, the script's parser
#: (caught at ``cli.answer_early``) gives each option whose converter or choices refuse ``nan`` a
#: case of its own.
_DRIVER = r"""
import argparse, contextlib, io, json, os, runpy, sys, traceback
from cobot_drill.run import cli

spec = json.load(sys.stdin)
heavy = tuple(spec["heavy"])
real_early = cli.answer_early


class Caught(BaseException):
    pass


def catch(main, check=None):
    raise Caught(main.parser())


def ran(*a, **k):
    raise SystemExit("ran")


def one(path, argv):
    sys.argv = [path, *argv]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            runpy.run_path(path, run_name="__main__")
            status = "returned"
        except SystemExit as exc:
            status = exc.code if exc.code is not None else 0
    return status, err.getvalue().splitlines()


def nan_cases(parser, required):
    out = []
    for a in parser._actions:
        if not a.option_strings or a.nargs == 0:
            continue
        refused = a.choices is not None and "nan" not in a.choices
        if a.type is not None and not refused:
            try:
                a.type("nan")
            except (argparse.ArgumentTypeError, ValueError):
                refused = True
        if refused:
            out.append([[*required, a.option_strings[-1], "nan"],
                        f"argument {'/'.join(a.option_strings)}: "])
    return out


def script(job):
    os.chdir(job["cwd"])
    os.environ["COBOT_DRILL_RUNS"] = os.path.join(job["cwd"], "runs")
    cli.answer_early = catch
    try:
        runpy.run_path(job["path"], run_name="__main__")
        return {"parser": False}
    except Caught as exc:
        parser = exc.args[0]
    cli.answer_early, cli.run = real_early, ran
    results = []
    heavy_at_start = sorted(m for m in heavy if m in sys.modules)
    for argv, says in [*job["cases"], *nan_cases(parser, job["required"])]:
        before = set(sys.modules)
        status, err = one(job["path"], argv)
        new = sorted(m for m in set(sys.modules) - before if m in heavy)
        results.append({"argv": argv, "says": says, "status": status, "err": err, "heavy": new})
    return {"parser": True, "heavy_at_start": heavy_at_start, "results": results}


report = {}
for name, job in spec["scripts"].items():
    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: this script only
        os.close(rfd)
        try:
            doc = script(job)
        except BaseException:
            doc = {"crashed": traceback.format_exc()}
        with os.fdopen(wfd, "w") as f:
            json.dump(doc, f)
        os._exit(0)
    os.close(wfd)
    with os.fdopen(rfd) as f:
        text = f.read()
    os.waitpid(pid, 0)
    report[name] = json.loads(text) if text else {"crashed": "no report"}
print(json.dumps(report))
"""


def _env(cwd: Path) -> dict[str, str]:
    return dict(os.environ, COBOT_DRILL_RUNS=str(cwd / "runs"))


def _files(d: Path) -> None:
    (d / "an.toml").write_text(_BAD_ANALYSIS)
    (d / "ctl.toml").write_text(_BAD_CONTROLLER)
    (d / "mats.toml").write_text(_TWO_MATERIALS)


def _written(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name not in _INPUTS)


@pytest.fixture(scope="module")
def light(tmp_path_factory) -> dict[str, tuple[Path, dict]]:
    """Per script: its working folder and the driver's report (one interpreter for all)."""
    jobs, dirs = {}, {}
    for script in LIGHT:
        d = dirs[script] = tmp_path_factory.mktemp(script[:-3])
        _files(d)
        required = _REQUIRED.get(script, [])
        cases = [(["--help"], ""), ([*required, "--no-such-option"], "unrecognized arguments")]
        cases += _CASES.get(script, [])
        jobs[script] = {"path": str(ROOT / "scripts" / script), "cwd": str(d),
                        "required": required, "cases": cases}  # fmt: skip
    p = subprocess.run(
        [sys.executable, "-c", _DRIVER], input=json.dumps({"heavy": HEAVY, "scripts": jobs}),
        capture_output=True, text=True, timeout=HANG_GUARD_S,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout)
    return {script: (dirs[script], report[script]) for script in LIGHT}


@pytest.mark.parametrize("script", LIGHT)
def test_help_and_bad_input_are_light(light, script):
    """--help (0), an unknown option, a bad value of each option and the script's own cases (2):
    one line ``script: error: ...``, nothing written, no heavy module imported."""
    cwd, doc = light[script]
    assert "crashed" not in doc, doc.get("crashed")
    assert doc["parser"], f"{script} does not call cli.answer_early"
    assert not doc["heavy_at_start"], doc["heavy_at_start"]
    for r in doc["results"]:
        argv, err = r["argv"], r["err"]
        assert not r["heavy"], (script, argv, r["heavy"])
        if argv == ["--help"]:
            assert r["status"] == 0, (argv, err)
            continue
        assert r["status"] == 2, (argv, r["status"], err)
        assert len(err) == 1 and err[0].startswith(f"{script}: error: "), (argv, err)
        assert r["says"] in err[0], (argv, err)
    assert _written(cwd) == [], _written(cwd)


@pytest.mark.parametrize("argv", [["--seed", "-1"], ["--help"]])
def test_run_drill_answers_as_a_program_without_the_heavy_imports(tmp_path, argv):
    """Issue 25's case, in an interpreter of its own: exit status, one line, no heavy module."""
    p = subprocess.run(
        [sys.executable, "-X", "importtime", str(ROOT / "scripts" / "run_drill.py"), *argv],
        capture_output=True, text=True, cwd=tmp_path, env=_env(tmp_path), timeout=HANG_GUARD_S,
    )  # fmt: skip
    lines = p.stderr.splitlines()
    modules = {ln.rsplit("|", 1)[1].strip() for ln in lines if ln.startswith("import time:")}
    err = [ln for ln in lines if not ln.startswith("import time:")]
    assert not sorted(m for m in modules if m in HEAVY), argv
    if argv == ["--help"]:
        assert p.returncode == 0 and not err, err
    else:
        assert p.returncode == 2 and len(err) == 1, err
        assert err[0].startswith("run_drill.py: error: argument --seed: -1 is outside"), err
    assert _written(tmp_path) == []


def test_every_script_is_listed():
    names = {p.name for p in (ROOT / "scripts").glob("*.py")}
    assert names == set(LIGHT)
    assert set(_CASES) <= names and set(_REQUIRED) <= names


_LAZY = """
import sys
import cobot_drill, cobot_drill.analysis
from cobot_drill.run import cli
from cobot_drill.run.mujoco_log import route_mujoco_log
from cobot_drill.run.outputs import RunDir
route_mujoco_log(sys.argv[1])  # before MuJoCo is imported: applied when it is
assert not [m for m in {heavy} if m in sys.modules], sorted(sys.modules)
assert cobot_drill.load_robot.__name__ == "load_named_robot"
assert cobot_drill.analysis.MapGrid().n_m == 200
import mujoco
assert mujoco.MjLogConfig.get().logfile == sys.argv[1], mujoco.MjLogConfig.get().logfile
"""


def test_package_exports_are_lazy_and_the_mujoco_log_waits_for_mujoco(tmp_path):
    log = str(tmp_path / "log.txt")
    code = _LAZY.format(heavy=HEAVY)
    p = subprocess.run([sys.executable, "-c", code, log], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_the_light_lists_agree_with_the_model_layer():
    """The light copies of defaults (run/quantities.py) are the defaults of the heavy layers; the
    light reads of the fault scenarios' trial labels and of the variants' names, the loaders'."""
    import numpy as np

    from cobot_drill import constants as C
    from cobot_drill.analysis import MapGrid
    from cobot_drill.config import load_toml
    from cobot_drill.experiments.episodes import EpisodeSettings
    from cobot_drill.experiments.variants import load_variants
    from cobot_drill.identification import SweepConfig
    from cobot_drill.model.robots import robot_names
    from cobot_drill.run import cli
    from cobot_drill.run import quantities as q
    from cobot_drill.validation.empirical import DEFAULT_MASSES
    from cobot_drill.validation.scenarios import fault_scenario_files, load_fault_scenario

    assert cli.robot_names() == robot_names()
    assert q.N_ARM == C.N_ARM
    g = MapGrid()
    assert q.PAPER_GRID == {"m_max": g.m_max, "b_max": g.b_max, "n_m": g.n_m, "n_b": g.n_b}
    ep = EpisodeSettings()
    assert q.EPISODE_DEFAULTS == {k: getattr(ep, k) for k in q.EPISODE_DEFAULTS}
    sweep = SweepConfig()
    assert q.SWEEP_DEFAULTS == {k: getattr(sweep, k) for k in q.SWEEP_DEFAULTS}
    m = q.EMPIRICAL_MASSES
    assert DEFAULT_MASSES == tuple(np.linspace(m["m_min"], m["m_max"], m["n_m"]))
    for path in fault_scenario_files():  # run_faults.py --only, read with tomllib
        assert cli.fault_scenario_labels(path) == load_fault_scenario(path).labels(), path
    assert list(load_toml("operator_variants")) == [v.name for v in load_variants()]


@pytest.mark.parametrize(
    "argv",
    [
        ["bench_trials_batch.py", "--batches", "1"],
        ["cartesian_map.py", "--n-m", "2", "--plants", "sim"],
        ["empirical_map.py", "--n-m", "2"],
    ],
)
def test_scripts_refuse_an_arm_without_the_drilling_scene(tmp_path, argv):
    """--robot panda (no drilling tool or scene): one line, exit 2, before any work (was an
    internal error from the Panda's missing meshes)."""
    script, *rest = argv
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), "--robot", "panda", *rest],
        capture_output=True, text=True, cwd=tmp_path, timeout=HANG_GUARD_S,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "has no drilling tool and scene" in lines[0], r.stderr
    assert not any(tmp_path.iterdir())


def test_validate_poles_refuses_an_arm_without_the_drilling_scene(tmp_path):
    """--robot panda: one line, exit 2, before any episode (was an internal error)."""
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "validate_poles.py"), "--robot", "panda",
         "--out", str(tmp_path / "o")],
        capture_output=True, text=True, cwd=tmp_path, timeout=HANG_GUARD_S,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "has no drilling tool and scene" in lines[0], r.stderr
    assert not (tmp_path / "o").exists()
