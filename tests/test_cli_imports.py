"""The command line answers before the heavy imports: ``--help`` and bad input of each script end
without loading the simulator, the multibody library, SciPy's signal processing, python-control
or Matplotlib (the modules are read from ``python -X importtime``, not timed; the time itself is
measured by ``scripts/bench_cli.py``)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Modules a rejected or --help command line must not import.
HEAVY = ("mujoco", "pinocchio", "matplotlib", "control", "scipy.signal", "numpy")

#: Scripts whose options are all checked before their heavy imports.
LIGHT = [
    "bench_boundary.py", "bench_cli.py", "bench_identify.py", "bench_maps.py", "compare_sets.py",
    "findings_robustness.py", "reproduce_paper.py", "run_drill.py", "run_faults.py",
    "show_model.py", "stability_map.py", "transparency_map.py", "validate_poles.py",
    "workspace_map.py",
]  # fmt: skip
#: Scripts whose parser still needs a heavy module, and which one (not yet light).
HEAVY_PARSER = {
    "identify.py": "SweepConfig's ranges (identification.sweep)",
    "empirical_map.py": "EpisodeSettings' and CommandFaults' ranges (experiments.episodes)",
    "bench_empirical.py": "EpisodeSettings' ranges (experiments.episodes)",
    "design_admittance.py": "the design's margins (analysis.design)",
    "bench_trial.py": "argparse after the imports",
    "snapshot.py": "argparse after the imports (recording.snapshot)",
}


def _run(script: str, *argv: str, cwd: Path) -> tuple[int, list[str], set[str]]:
    """(exit status, stderr lines other than import times, modules imported)."""
    env = dict(os.environ, COBOT_DRILL_RUNS=str(cwd / "runs"))
    p = subprocess.run(
        [sys.executable, "-X", "importtime", str(ROOT / "scripts" / script), *argv],
        capture_output=True, text=True, cwd=cwd, env=env, timeout=120,
    )  # fmt: skip
    lines = p.stderr.splitlines()
    modules = {ln.rsplit("|", 1)[1].strip() for ln in lines if ln.startswith("import time:")}
    return p.returncode, [ln for ln in lines if not ln.startswith("import time:")], modules


def _check(script: str, argv: list[str], status: int, tmp_path: Path, says: str = "") -> None:
    rc, err, modules = _run(script, *argv, cwd=tmp_path)
    assert rc == status, (argv, err)
    if status == 2:
        assert len(err) == 1 and err[0].startswith(f"{script}: error: "), err
        assert says in err[0], err
    assert not sorted(m for m in modules if m in HEAVY), (script, argv)
    assert list(tmp_path.iterdir()) == [p for p in tmp_path.iterdir() if p.suffix == ".toml"]


@pytest.mark.parametrize("script", LIGHT)
def test_help_and_unknown_options_are_light(tmp_path, script):
    _check(script, ["--help"], 0, tmp_path)
    _check(script, ["--no-such-option"], 2, tmp_path, "unrecognized arguments")


def test_every_script_is_listed():
    names = {p.name for p in (ROOT / "scripts").glob("*.py")}
    assert names == set(LIGHT) | set(HEAVY_PARSER)


_BAD_ANALYSIS = "[bounds]\nbogus = 1.0\n"
_BAD_CONTROLLER = "[controller]\nadmittance_rate_hz = 5.0\n"


@pytest.mark.parametrize(
    ("script", "argv", "says"),
    [
        ("run_drill.py", ["--seed", "-1"], "argument --seed: -1 is outside the allowed range"),
        ("run_drill.py", ["--m", "1e5", "--b", "900"], "[0.01, 1000] kg"),
        ("run_drill.py", ["--set", "IV"], "unknown parameter set 'IV'"),
        ("run_drill.py", ["--human", "nope"], "human scenario not found"),
        ("run_drill.py", ["--set", "II", "--config", "an.toml"], "an.toml: [bounds]: unknown key"),
        ("run_drill.py", ["--set", "II", "--controller", "ctl.toml"], "admittance_rate_hz = 5.0"),
        ("compare_sets.py", ["--config", "an.toml"], "an.toml: [bounds]: unknown key 'bogus'"),
        ("stability_map.py", ["--n-m", "1"], "argument --n-m: 1 is outside"),
        ("stability_map.py", ["--controller", "ctl.toml"], "is outside the allowed range [10"),
        ("transparency_map.py", ["--config", "an.toml"], "unknown key 'bogus'"),
        ("show_model.py", ["--robot", ""], "argument --robot"),
        ("run_faults.py", ["--controller", "ctl.toml"], "is outside the allowed range [10"),
        ("validate_poles.py", ["--controller", "ctl.toml"], "is outside the allowed range [10"),
        ("workspace_map.py", ["--controller", "ctl.toml"], "is outside the allowed range [10"),
        ("findings_robustness.py", ["--controller", "ctl.toml"], "is outside the allowed range"),
    ],
)
def test_bad_input_is_rejected_before_the_heavy_imports(tmp_path, script, argv, says):
    (tmp_path / "an.toml").write_text(_BAD_ANALYSIS)
    (tmp_path / "ctl.toml").write_text(_BAD_CONTROLLER)
    _check(script, argv, 2, tmp_path, says)


_LAZY = """
import sys
import cobot_drill, cobot_drill.analysis
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir, route_mujoco_log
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
    from cobot_drill.analysis import MapGrid
    from cobot_drill.model.robots import robot_names
    from cobot_drill.run import cli
    from cobot_drill.run.quantities import PAPER_GRID

    assert cli.robot_names() == robot_names()
    g = MapGrid()
    assert PAPER_GRID == {"m_max": g.m_max, "b_max": g.b_max, "n_m": g.n_m, "n_b": g.n_b}
