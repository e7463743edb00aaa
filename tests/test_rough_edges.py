"""Issue 26: the rough edges a researcher's own study hit, each at its mechanism.

One study (a 250 Hz controller with an 8 Hz Tustin filter, an analysis file with one extra
sample of delay, an own operator and board) runs through the trials, a map and the design: the
same controller reaches all three and their records. Then: an inconclusive verdict without
evidence, materials without silent defaults, one meaning of ``--config``, the episode's real
minimum length, outputs that name their plant and loops, a cost C independent of the grid, units
in every npz, overlays that scale, labels that do not collide.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import io
import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cobot_drill.config import DEFAULT_ROBOT

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER_250 = """[controller]
admittance_rate_hz = 250.0
filter_cutoff_hz = 8.0
filter_order = 2
admittance_method = "tustin"
reference_mode = "interpolate"
"""
PLYWOOD = """[plywood]
k_e = 25000.0
b_e = 50.0
cut_rate = 6.8e-5
thrust_threshold = 8.0
thickness = 0.010
density_std = 0.05
density_corr_length_m = 0.0006
"""
_MODULES: dict[str, Any] = {}


def _module(script: str) -> Any:
    if script not in _MODULES:
        spec = importlib.util.spec_from_file_location(
            f"rough_{script[:-3]}", ROOT / "scripts" / script
        )
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _MODULES[script] = mod
    return _MODULES[script]


def _run(script: str, args: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = _module(script).main(args)
    assert rc == 0, (script, args)
    return out.getvalue()


#: A design run small enough for a test: the paper's sampled loop, 5 rays x 5 masses.
_QUICK_DESIGN = ("--model", "paper-sampled", "--n-rays", "5", "--n-masses", "5")


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> dict[str, Any]:
    """The study's files and its three runs: a 2 s trial (recorded), a map and the design."""
    d = tmp_path_factory.mktemp("study")
    (d / "c250.toml").write_text(CONTROLLER_250)
    (d / "analysis.toml").write_text("[sampled]\ndelay_samples = 1\n")
    (d / "ply.toml").write_text(PLYWOOD)
    (d / "op.toml").write_text(
        "[human]\nm_h = 1.2\nb_h = 35.0\nk_h = 250.0\nreaction_delay_s = 0.15\n"
    )
    (d / "short.toml").write_text("[trial]\nmax_duration_s = 2.0\n")  # ends before any contact
    common = ["--controller", str(d / "c250"), "--config", str(d / "analysis")]
    drill = _run(
        "run_drill.py",
        [
            "--set",
            "II",
            "--reps",
            "1",
            "--trial",
            str(d / "short"),
            "--human",
            str(d / "op"),
            "--material",
            str(d / "ply"),
            *common,
            "--out",
            str(d / "trials"),
        ],
    )
    smap = _run(
        "stability_map.py",
        ["--n-m", "4", "--n-b", "4", "--n-robust", "0", *common, "--out", str(d / "map")],
    )
    design = _run("design_admittance.py", [*_QUICK_DESIGN, *common, "--out", str(d / "design")])
    return {"dir": d, "drill": drill, "map": smap, "design": design}


def test_one_controller_in_trials_map_design_and_records(study) -> None:
    d = study["dir"]
    want = {
        "admittance_rate_hz": 250.0,
        "filter_cutoff_hz": 8.0,
        "filter_order": 2,
        "admittance_method": "tustin",
        "reference_mode": "interpolate",
    }
    trials = json.loads((d / "trials" / "summary.json").read_text())["configuration"]
    maps = json.loads((d / "map" / "stability_map.json").read_text())["configuration"]
    design = json.loads((d / "design" / "design.json").read_text())
    for where, rec in (
        ("trials", trials["controller"]),
        ("map", maps["controller"]),
        ("design", design["controller"]),
        ("design record", design["configuration"]["controller"]),
        ("design analysis", design["configuration"]["analysis"]["controller"]),
    ):
        assert {k: rec[k] for k in want} == want, where
    assert trials["files"]["controller"] == str(d / "c250.toml")
    assert design["configuration"]["files"]["controller"] == str(d / "c250.toml")
    # the sampled loop: the controller's rate and method, [sampled] delay_samples of --config
    for s in (maps["sampling"], design["sampling"]):
        assert (s["fs_hz"], s["admittance_method"], s["delay_samples"]) == (250.0, "tustin", 1)
    assert "controller " + str(d / "c250.toml") in study["design"]
    assert "loop sampled at 250 Hz, 1 extra sample(s)" in study["design"]


def test_design_rate_override_is_recorded(tmp_path) -> None:
    _run(
        "design_admittance.py",
        [*_QUICK_DESIGN, "--rate", "250", "--delay", "2", "--out", str(tmp_path / "o")],
    )
    d = json.loads((tmp_path / "o" / "design.json").read_text())
    assert d["controller"]["admittance_rate_hz"] == 250.0
    assert d["configuration"]["analysis"]["controller"]["admittance_rate_hz"] == 250.0
    assert d["sampling"]["fs_hz"] == 250.0 and d["sampling"]["delay_samples"] == 2


def test_no_contact_is_inconclusive_naming_why(study) -> None:
    s = json.loads((study["dir"] / "trials" / "summary.json").read_text())
    line = s["prediction_vs_trials"]
    assert line.startswith("prediction vs trials: inconclusive: no trial was in contact")
    assert "the safety monitor needs 0.80 s" in line and "depth at most 0.00 mm" in line
    assert line in study["drill"]


def _metrics(pen_s: float, stop: str | None = None, depth: float = 1.0):
    from cobot_drill.experiments.metrics import TrialMetrics

    zero = {f.name: 0.0 for f in dataclasses.fields(TrialMetrics)}
    return TrialMetrics(
        **zero
        | {
            "rep": 0,
            "hole": 0,
            "completed": False,
            "safety_stop": stop,
            "stop_time_s": 1.0 if stop else None,
            "contact_losses": 0,
            "duration_pen_s": pen_s,
            "depth_mm": depth,
        }
    )


class _Prediction:
    """What prediction_vs_trials reads of a ScenarioPrediction."""

    verdicts = (dataclasses.make_dataclass("V", ["label", "stable"])("paper", True),)

    def compare(self, oscillated: bool, seen: str) -> str:
        return f"compared {oscillated}: {seen}"


@pytest.mark.parametrize(
    ("pen_s", "stop", "state", "phrase"),
    [
        ((0.0,), None, None, "no trial was in contact"),
        ((0.5, 0.79), None, None, "longest contact 0.79 s"),
        ((0.5, 3.0), None, False, "1 trial(s) in contact for at least 0.80 s, 1 without"),
        ((0.1,), "growing_oscillation", True, "stopped for oscillation"),
    ],
)
def test_evidence_needs_the_monitors_contact_time(pen_s, stop, state, phrase) -> None:
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.experiments.session import SetResult
    from cobot_drill.report.sets import min_contact_s, observed, prediction_vs_trials

    assert min_contact_s() == pytest.approx(0.8)  # (3 + 1) windows of 0.2 s
    ms = tuple(_metrics(p, stop) for p in pen_s)
    r = SetResult("x", AdmittancePair(20.0, 900.0), 0, (), ms)
    got, seen = observed(r)
    assert got is state and phrase in seen
    line = prediction_vs_trials(_Prediction(), r)
    if state is None:
        assert line.startswith("prediction vs trials: inconclusive: ") and "untested" in line
    else:
        assert line.startswith(f"compared {state}")


def test_material_states_every_physical_parameter(tmp_path) -> None:
    from cobot_drill.errors import ConfigError
    from cobot_drill.resources import scenarios_dir
    from cobot_drill.world.workpiece import Material, load_material

    f = tmp_path / "ply.toml"
    f.write_text("[ply]\nb_e = 50.0\ncut_rate = 6.8e-5\n")
    with pytest.raises(ConfigError, match=r"ply\.toml: \[ply\]\.k_e is missing: every key"):
        load_material(str(f))
    full = tmp_path / "full.toml"
    full.write_text(PLYWOOD)
    assert load_material(str(full)) == Material(
        "plywood", 25000.0, 50.0, 6.8e-5, 8.0, 0.01, 0.05, 0.0006
    )
    for name in ("strand_board", "stiff_board"):  # the packaged ones state every key
        assert load_material(name).name == name
    assert load_material(str(ROOT / "examples" / "study" / "mdf")).k_e == 40000.0
    assert (scenarios_dir() / "materials.toml").is_file()


def test_config_means_analysis_settings_everywhere() -> None:
    """--config is the analysis settings file in every script that has it; identify.py's joint
    angles are --pose."""
    for path in sorted((ROOT / "scripts").glob("*.py")):
        text = path.read_text()
        if "build_parser" not in text or path.name.startswith("bench_"):
            continue
        parser = _module(path.name).build_parser()
        opts = {o: a for a in parser._actions for o in a.option_strings}
        if "--config" in opts:
            assert "analysis settings" in (opts["--config"].help or ""), path.name
    p = _module("identify.py").build_parser()
    assert p.parse_args(["--pose", "nom"]).pose == "nom"
    assert "--config" not in {o for a in p._actions for o in a.option_strings}


def test_episode_duration_states_its_real_minimum() -> None:
    from cobot_drill.errors import ConfigError
    from cobot_drill.experiments.episodes import MIN_FIT_S, EpisodeSettings

    s = EpisodeSettings()
    assert s.min_duration_s == pytest.approx(4.0 + 0.02 + 0.5 + MIN_FIT_S)  # 6.02 s
    EpisodeSettings(duration_s=s.min_duration_s)
    with pytest.raises(ConfigError, match=r"duration_s >= 6\.02 s"):
        EpisodeSettings(duration_s=6.0)
    conv = next(
        a
        for a in _module("empirical_map.py").build_parser()._actions
        if "--duration" in a.option_strings
    ).type
    assert conv("6.02") == pytest.approx(6.02) and conv.bounds.startswith("[6.02, 120]")


def test_map_header_and_figures_name_the_plant_and_loops(tmp_path, monkeypatch) -> None:
    from cobot_drill.report import maps

    titles: list[str] = []
    real = maps.plot_field

    def spy(*args: Any, **kw: Any) -> Any:
        titles.append(args[5])
        return real(*args, **kw)

    monkeypatch.setattr(maps, "plot_field", spy)
    out = _run(
        "stability_map.py",
        ["--n-m", "4", "--n-b", "4", "--n-robust", "3", "--out", str(tmp_path / "p")],
    )
    assert out.splitlines()[0] == (
        "the paper's G; continuous and sampled at 500 Hz (Y backward_euler, +0 samples)"
    )
    assert "the paper's G, continuous loop (H at 5 Hz)" in titles[0]
    out = _run(
        "stability_map.py",
        [
            "--plant",
            "sim",
            "--n-m",
            "3",
            "--n-b",
            "3",
            "--n-robust",
            "0",
            "--no-discrete",
            "--out",
            str(tmp_path / "s"),
        ],
    )
    assert out.splitlines()[0].startswith(f"{DEFAULT_ROBOT} as simulated (G at ")
    assert out.splitlines()[0].endswith("; continuous loop")


def test_run_banner_names_operator_file_and_discretisation(study) -> None:
    d = study["dir"]
    line = next(x for x in study["drill"].splitlines() if x.startswith("running 1 trial(s)"))
    assert f"operator {d / 'op.toml'}" in line
    assert "controller at 250 Hz with H at 8 Hz (order 2), Y tustin, references interpolate" in line
    assert f"from {d / 'c250.toml'}" in line


def test_cost_does_not_depend_on_the_grid_size() -> None:
    from cobot_drill.analysis.plant import paper_plant
    from cobot_drill.analysis.settings import CostSettings
    from cobot_drill.analysis.transparency import cost_frequencies_hz, cost_weights, parasitic_cost

    g = paper_plant()
    c = {n: float(parasitic_cost(g, 20.0, 900.0, CostSettings(n_freq=n))) for n in (100, 200, 463)}
    assert max(c.values()) - min(c.values()) < 2e-4  # was a sum: 231 against 463
    # the paper's sum over Σ W: the same ranking of pairs on a grid
    cs = CostSettings()
    f = cost_frequencies_hz(cs)
    w = cost_weights(f, cs)
    from cobot_drill.analysis.transparency import parasitic_impedance

    total = float(np.log10(parasitic_impedance(g, 20.0, 900.0, f)) @ w)
    assert c[200] == pytest.approx(total / w.sum(), rel=1e-12)


def test_every_npz_array_has_a_unit(study) -> None:
    with np.load(study["dir"] / "trials" / "trial_00.npz") as f:
        units = dict(f["units"])
        assert set(f.files) - {"units"} == set(units)
    assert units["F_h"] == "N" and units["t"] == "s" and units["v"] == "m/s"
    assert units["event_t"] == "s" and units["q"] == "rad"


def test_video_overlay_scales_with_the_frame() -> None:
    from cobot_drill.recording.video import HUD_FRAME_FRACTION, layout

    small, big = layout(640, 368), layout(1280, 720)
    assert small.hud_size[0] == round(HUD_FRAME_FRACTION * 640)  # 211 px, not 500
    assert small.hud_size[1] <= 0.3 * 368
    assert big.hud_size[0] == pytest.approx(2 * small.hud_size[0], abs=1)
    for lay, (w, h) in ((small, (640, 368)), (big, (1280, 720))):
        x, y = lay.hud_xy
        assert x + lay.hud_size[0] <= w and y >= 0  # inside the frame, top right
        for caption_px in (100.0, 0.8 * w):  # beside the display if it fits, else at the bottom
            cx, cy = lay.caption_xy(w, h, caption_px)
            beside = cx + caption_px <= x
            assert beside or cy > y + lay.hud_size[1]


def test_viewer_force_labels_in_one_column_apart(study) -> None:
    from rerun.chunk import RrdReader

    from cobot_drill.recording.trial import LABEL_ORDER, LABEL_ROW_M

    pos: dict[str, np.ndarray] = {}
    for ch in RrdReader(study["dir"] / "trials" / "trial_00.rrd").stream():
        path = str(ch.entity_path)
        rb = ch.to_record_batch()
        for name in LABEL_ORDER:
            col = "Points3D:positions"
            if path == f"/world/forces/{name}_label" and col in rb.schema.names:
                pos[name] = np.array(rb.column(col).to_pylist()[0][0])
    assert set(pos) == set(LABEL_ORDER)
    for upper, lower in itertools.pairwise(LABEL_ORDER):
        assert pos[upper][:2] == pytest.approx(pos[lower][:2])  # one column
        assert pos[upper][2] - pos[lower][2] == pytest.approx(LABEL_ROW_M)


def _overlaps(texts, renderer) -> list[tuple[str, str]]:
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts]
    return [(a, b) for (a, ba), (b, bb) in itertools.combinations(boxes, 2) if ba.overlaps(bb)]


def test_design_cost_labels_do_not_overlap() -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from cobot_drill.analysis import robustness as rob
    from cobot_drill.analysis.design import design_map, plot_design
    from cobot_drill.analysis.models import ScalarLoop
    from cobot_drill.analysis.plant import paper_plant
    from cobot_drill.analysis.settings import Bounds, CostSettings, FilterSettings

    model = ScalarLoop(paper_plant(), filt=FilterSettings(), label="paper")
    engine = rob.RayEngine(model)
    grid = rob.RayGrid.covering((1.0, 60.0), (10.0, 1600.0), 21, 21)
    box = rob.UncertaintyBox.from_bounds(Bounds())
    dmap = design_map(engine, model.plant, grid, box, CostSettings(), engine.filt)
    ax = Figure(figsize=(7.0, 5.2)).subplots()
    plot_design(dmap, ax=ax)
    canvas = FigureCanvasAgg(ax.figure)
    canvas.draw()
    r = canvas.get_renderer()
    labels = [t for t in ax.texts if t.get_text().startswith("C=")]
    assert len(labels) >= 5 and not _overlaps(labels, r)
    legend = ax.get_legend().get_window_extent(r)
    assert not any(t.get_window_extent(r).overlaps(legend) for t in labels)


def test_set_labels_stay_below_the_title() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cobot_drill import (
        Bounds,
        MapGrid,
        corners_from_bounds,
        load_sets,
        paper_plant,
        plot_stability,
        plot_transparency,
        stability_map,
        transparency_map,
    )

    g = paper_plant()
    sm = stability_map(g, 17000.0, MapGrid(n_m=12, n_b=12), corners_from_bounds(Bounds()))
    fig, axes = plt.subplots(2, 2, figsize=(8, 6))
    plot_stability(sm, load_sets(), ax=axes[0, 0])
    plot_stability(sm, load_sets(), ax=axes[0, 1])
    plot_transparency(transparency_map(g, sm), load_sets(), axes=(axes[1, 0], axes[1, 1]))
    fig.tight_layout()
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in axes.ravel():
        box = ax.get_window_extent(r)
        for t in ax.texts:  # every set's name inside its axes, so off the title
            e = t.get_window_extent(r)
            assert box.y0 <= e.y0 and e.y1 <= box.y1, t.get_text()
    plt.close(fig)


def test_poles_and_faults_run_the_controller_file(study, tmp_path, monkeypatch, capsys) -> None:
    """validate_poles.py and run_faults.py take --controller too: it reaches the episodes and
    the trials, and the record."""
    from cobot_drill.control.spec import load_controller_spec

    c250 = load_controller_spec(str(study["dir"] / "c250"))
    seen: dict[str, Any] = {}

    class Stop(Exception):
        pass

    def poles(**kw: Any) -> Any:
        seen["poles"] = kw["settings"].controller
        raise Stop

    poles_mod = _module("validate_poles.py")
    monkeypatch.setattr(poles_mod, "run_poles", poles)
    argv = ["--controller", str(study["dir"] / "c250"), "--out", str(tmp_path / "p")]
    with contextlib.suppress(Stop), contextlib.redirect_stdout(io.StringIO()):
        poles_mod.main(argv)
    assert seen["poles"] == c250

    def faults(robot: Any, sc: Any, only: Any, controller: Any = None) -> list:
        seen["faults"] = controller
        return []

    faults_mod = _module("run_faults.py")
    monkeypatch.setattr(faults_mod, "run_fault_scenario", faults)
    _run(
        "run_faults.py",
        ["release", "--controller", str(study["dir"] / "c250"), "--out", str(tmp_path / "f")],
    )
    assert seen["faults"] == c250
    rec = json.loads((tmp_path / "f" / "faults.json").read_text())["configuration"]
    assert rec["controller"]["admittance_rate_hz"] == 250.0
    assert rec["controller_file"] == str(study["dir"] / "c250.toml")


def test_operator_defaults_taken_are_named(tmp_path):
    """An operator file may leave keys out (they take HumanParams' defaults): run_drill.py prints
    and records which, with their values."""
    from cobot_drill.config import defaults_taken
    from cobot_drill.world.human import HumanParams, load_human

    f = tmp_path / "op.toml"
    f.write_text("[human]\nm_h = 4.0\nk_h = 250.0\n")
    taken = defaults_taken(HumanParams, f, "human")
    assert "m_h" not in taken and "k_h" not in taken
    assert taken["b_h"] == load_human(str(f)).b_h and "reaction_delay_s" in taken
    assert defaults_taken(HumanParams, "human", "human").keys() <= taken.keys()


def test_paper_task_with_own_free_axes_has_no_guide_metrics() -> None:
    """An own controller freeing y beside x in the paper's task (not the guide task): the trial
    runs and its metrics leave the guide task's fields empty (they needed its planned path; a
    (n, 2) x_axes crashed against the 3-D task frame)."""
    from cobot_drill.control.spec import ControllerSpec
    from cobot_drill.experiments.api import run_trial

    spec = ControllerSpec(axis_modes=("admittance", "admittance", "held"))
    r = run_trial(20.0, 900.0, controller=spec, robot=DEFAULT_ROBOT, seed=0)
    assert r.completed
    assert r.outcome.log.axes["x_axes"].shape[1] == 2
    assert r.metrics.lateral_error_at_contact_mm is None
    assert r.metrics.path_deviation_max_mm is None
