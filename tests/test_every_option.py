"""Every option of the map scripts does something (issue 19, item 4): changing it changes the
written JSON - its results where the option is a setting of the computation - or the option is
rejected. In-process (``main([...])``) on tiny grids.

The empirical map's options that set the episodes are checked where they take effect: the
arguments reaching :func:`~cobot_drill.validation.empirical.boundary_map` (the search itself is
replaced by a recording stub returning one real, cached map, so the default suite stays fast)
and the record; ``-m slow`` runs the episodes for each and checks that the simulated boundary
itself moves. A test fails when a script gains an option that no case here covers.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
SMALL = ["--n-m", "6", "--n-b", "6"]
#: One mass, one corner, the shortest episodes the fit allows.
EMPIRICAL = ["--n-m", "1", "--m-min", "50", "--corner", "0,0", "--duration", "6.1",
             "--robot", "iiwa7"]  # fmt: skip

_MODULES: dict[str, Any] = {}


def _module(script: str) -> Any:
    if script not in _MODULES:
        spec = importlib.util.spec_from_file_location(
            f"every_{script[:-3]}", ROOT / "scripts" / script
        )
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _MODULES[script] = mod
    return _MODULES[script]


def _options(script: str) -> set[str]:
    parser = _module(script).main.parser()
    return {a.option_strings[0] for a in parser._actions if a.option_strings and a.dest != "help"}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """A researcher's own settings: heavier operator bounds, a softer hand, an extra sample of
    delay, the cost weighted up to 4 Hz; a controller at 1 kHz with a 10 Hz filter."""
    d = tmp_path_factory.mktemp("own")
    analysis = (SCENARIOS / "analysis.toml").read_text()
    assert "m_h_max = 5.0" in analysis and "weight_fc_hz = 5.0" in analysis
    for old, new in (("m_h_max = 5.0", "m_h_max = 8.0"), ("k_h_max = 401.0", "k_h_max = 300.0"),
                     ("delay_samples = 0", "delay_samples = 1"),
                     ("weight_fc_hz = 5.0", "weight_fc_hz = 4.0")):  # fmt: skip
        analysis = analysis.replace(old, new)
    (d / "heavy.toml").write_text(analysis)
    ctrl = (SCENARIOS / "controller.toml").read_text()
    assert "admittance_rate_hz = 500.0" in ctrl and "filter_cutoff_hz = 5.0" in ctrl
    ctrl = ctrl.replace("admittance_rate_hz = 500.0", "admittance_rate_hz = 1000.0")
    (d / "fast.toml").write_text(ctrl.replace("filter_cutoff_hz = 5.0", "filter_cutoff_hz = 10.0"))
    return {"config": d / "heavy.toml", "controller": d / "fast.toml"}


def _run(script: str, args: list[str], out: Path, name: str) -> dict[str, Any]:
    with contextlib.redirect_stdout(io.StringIO()):
        rc = _module(script).main([*args, "--out", str(out)])
    assert rc == 0, (script, args)
    return json.loads((out / name).read_text())


def _results(doc: dict[str, Any]) -> dict[str, Any]:
    """What a run computed: the record without its configuration and provenance."""
    return {k: v for k, v in doc.items() if k not in ("configuration", "provenance")}


# --- stability_map.py and transparency_map.py --------------------------------------------------
#: option -> the argv that changes it from the default (own files: ``{config}``, ``{controller}``).
_SHARED = {
    "--keq": ["--keq", "9000"],
    "--robot": ["--robot", "panda"],
    "--plant": ["--plant", "model"],
    "--m-max": ["--m-max", "40"],
    "--b-max": ["--b-max", "1200"],
    "--n-m": ["--n-m", "7"],
    "--n-b": ["--n-b", "7"],
    "--m-min": ["--m-min", "3"],
    "--b-min": ["--b-min", "300"],
    "--config": ["--config", "{config}"],
    "--controller": ["--controller", "{controller}"],
    "--pair": ["--pair", "35,1100"],
}
_STABILITY = _SHARED | {
    "--discrete": ["--discrete"],
    "--fs": ["--discrete", "--fs", "1000"],  # against the sampled base
    "--delay": ["--discrete", "--delay", "1"],
    "--admittance": ["--discrete", "--admittance", "tustin"],
    "--n-robust": ["--n-robust", "3"],
}
#: The sampled loop's options are changed against a base with it (the others without: cheaper).
_SAMPLED = ("--fs", "--delay", "--admittance")
_CONTINUOUS = [*SMALL, "--n-robust", "0", "--no-discrete"]
_MAPS = {
    "stability_map.py": ("stability_map.json", _CONTINUOUS, _STABILITY),
    "transparency_map.py": ("transparency_map.json", SMALL, _SHARED),
}
_REFS: dict[tuple[str, bool], dict[str, Any]] = {}


def _fill(argv: list[str], files: dict[str, Path]) -> list[str]:
    return [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]


def _ref(script: str, sampled: bool, folder: Path) -> dict[str, Any]:
    name, base, _ = _MAPS[script]
    if (script, sampled) not in _REFS:
        _REFS[script, sampled] = _run(script, [*base, *(["--discrete"] if sampled else [])],
                                      folder, name)  # fmt: skip
    return _REFS[script, sampled]


@pytest.mark.parametrize("script", sorted(_MAPS))
def test_every_map_option_is_covered(script) -> None:
    assert _options(script) == set(_MAPS[script][2]) | {"--out"}


@pytest.mark.parametrize(("script", "option"), [(s, o) for s in sorted(_MAPS) for o in _MAPS[s][2]])
def test_map_option_changes_the_result(tmp_path, files, script, option) -> None:
    name, base, cases = _MAPS[script]
    ref = _ref(script, option in _SAMPLED, tmp_path / "ref")
    doc = _run(script, [*base, *_fill(cases[option], files)], tmp_path / "new", name)
    assert _results(doc) != _results(ref), option
    assert doc["configuration"] != ref["configuration"], option  # and the record says so


@pytest.mark.parametrize("script", sorted(_MAPS))
def test_map_out_chooses_the_folder(tmp_path, script) -> None:
    name, base, _ = _MAPS[script]
    doc = _run(script, base, tmp_path / "here", name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["here"] and doc


def test_stability_without_the_sampled_loop(tmp_path) -> None:
    """--fs, --delay and --admittance set the sampled loop; with --no-discrete there is none:
    no sampled results, and the record says the sampling is off."""
    name, base, _ = _MAPS["stability_map.py"]
    doc = _run("stability_map.py", base, tmp_path / "o", name)
    assert doc.get("discrete") is None and doc["configuration"]["sampling"] is None


# --- empirical_map.py ---------------------------------------------------------------------------
_EMPIRICAL = {
    "--keq": ["--keq", "12000"],
    "--corner": ["--corner", "5,41"],
    "--robot": ["--robot", "iiwa7_paper_ideal"],
    "--m-min": ["--m-min", "40"],
    "--m-max": ["--n-m", "2", "--m-min", "40", "--m-max", "50"],  # one mass: --m-min only
    "--n-m": ["--n-m", "2", "--m-max", "60"],
    "--k-h-max": ["--k-h-max", "300"],
    "--duration": ["--duration", "7"],
    "--preload": ["--preload", "25"],
    "--latency-ms": ["--latency-ms", "2"],
    "--config": ["--config", "{config}"],
    "--controller": ["--controller", "{controller}"],
}
#: Options that do not change the episodes: where they act instead.
_EMPIRICAL_OTHER = ("--backend", "--workers", "--ray-address", "--pair", "--out")


def test_every_empirical_option_is_covered() -> None:
    assert _options("empirical_map.py") == set(_EMPIRICAL) | set(_EMPIRICAL_OTHER)


def _call_key(call: dict[str, Any]) -> tuple:
    s = call["settings"]
    return (tuple(call["masses"]), tuple(call["corners"]), call["k_eq"], call["robot"],
            call["k_h_max"], s)  # fmt: skip


_CALL = ("masses", "corners", "k_eq", "settings", "backend", "robot", "k_h_max")


@pytest.fixture(scope="module")
def base_map(tmp_path_factory) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """One real boundary map at the base settings (its episodes run once): the search's
    arguments, the record, the map."""
    mod = _module("empirical_map.py")
    seen: list[tuple[dict[str, Any], Any]] = []
    real = mod.boundary_map

    def record(*args: Any, **kw: Any) -> Any:
        bmap = real(*args, **kw)
        seen.append((dict(zip(_CALL, args, strict=False)) | kw, bmap))
        return bmap

    mp = pytest.MonkeyPatch()
    mp.setattr(mod, "boundary_map", record)
    try:
        doc = _run("empirical_map.py", EMPIRICAL, tmp_path_factory.mktemp("em") / "o",
                   "empirical_map.json")  # fmt: skip
    finally:
        mp.undo()
    return seen[0][0], doc, seen[0][1]


@pytest.fixture
def stub(monkeypatch, base_map) -> list[dict[str, Any]]:
    """boundary_map replaced by a recorder of its arguments returning the base map (no
    episodes)."""
    calls: list[dict[str, Any]] = []

    def record(*args: Any, **kw: Any) -> Any:
        calls.append(dict(zip(_CALL, args, strict=False)) | kw)
        return base_map[2]

    monkeypatch.setattr(_module("empirical_map.py"), "boundary_map", record)
    return calls


@pytest.mark.parametrize("option", sorted(_EMPIRICAL))
def test_empirical_option_reaches_the_episodes(tmp_path, files, stub, base_map, option) -> None:
    ref_call, ref, _ = base_map
    doc = _run("empirical_map.py", [*EMPIRICAL, *_fill(_EMPIRICAL[option], files)],
               tmp_path / "o", "empirical_map.json")  # fmt: skip
    assert _call_key(stub[-1]) != _call_key(ref_call), option  # the search's inputs differ
    assert doc["configuration"] != ref["configuration"], option  # and the record says so


def test_empirical_config_sets_corners_k_h_and_delay(tmp_path, files, stub) -> None:
    """--config: the corners of its bounds (without --corner), its k_h_max, its [sampled]
    delay as command latency of the episodes; --controller: the episodes' controller."""
    args = ["--n-m", "1", "--m-min", "50", "--duration", "6.1", "--config", str(files["config"]),
            "--controller", str(files["controller"])]  # fmt: skip
    _run("empirical_map.py", args, tmp_path / "o", "empirical_map.json")
    call = stub[-1]
    assert sorted({c.m_eq for c in call["corners"]}) == [0.0, 8.0]
    assert call["k_h_max"] == 300.0
    s = call["settings"]
    assert s.controller.admittance_rate_hz == 1000.0 and s.controller.filter_cutoff_hz == 10.0
    assert s.faults.command.latency_ms == 1  # one sample at 1 kHz


@pytest.mark.parametrize(
    ("argv", "changed"),
    [(["--backend", "process"], "backend"), (["--workers", "2"], "workers")],
)
def test_empirical_backend_and_workers(tmp_path, stub, base_map, argv, changed) -> None:
    """Where the episodes run: the backend reaching the search and the record differ; the
    results are the same (same inputs, same numbers)."""
    ref_call, ref, _ = base_map
    doc = _run("empirical_map.py", [*EMPIRICAL, *argv], tmp_path / "o", "empirical_map.json")
    assert _call_key(stub[-1]) == _call_key(ref_call)
    b0, b1 = ref_call["backend"], stub[-1]["backend"]
    assert (type(b0), vars(b0)) != (type(b1), vars(b1))
    assert doc["configuration"][changed] != ref["configuration"][changed]
    assert doc["points"] == ref["points"]


def test_empirical_ray_address(tmp_path, stub, capsys, monkeypatch) -> None:
    """--ray-address joins a Ray cluster: without --backend ray it is an error (exit 2, nothing
    run); with it, the address reaches the backend of the search and the record."""
    from cobot_drill.run.backends import RayBackend

    calls = len(stub)
    rc = _module("empirical_map.py").main([*EMPIRICAL, "--ray-address", "auto", "--out",
                                           str(tmp_path / "x")])  # fmt: skip
    assert rc == 2 and "--ray-address needs --backend ray" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and len(stub) == calls
    doc = _run("empirical_map.py",
               [*EMPIRICAL, "--backend", "ray", "--ray-address", "ray://head:10001"],
               tmp_path / "o", "empirical_map.json")  # fmt: skip
    backend = stub[-1]["backend"]
    assert isinstance(backend, RayBackend) and backend.address == "ray://head:10001"
    assert doc["configuration"]["ray_address"] == "ray://head:10001"


def test_empirical_pair_and_out(tmp_path, stub, base_map) -> None:
    _, ref, _ = base_map
    doc = _run("empirical_map.py", [*EMPIRICAL, "--pair", "50,900"], tmp_path / "o",
               "empirical_map.json")  # fmt: skip
    assert ref["pairs"] == {} and doc["pairs"]["50,900"]["above_everywhere"] is True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


@pytest.mark.slow
@pytest.mark.parametrize("option", sorted(_EMPIRICAL))
def test_empirical_option_moves_the_boundary(tmp_path, files, base_map, option) -> None:
    """The episodes themselves: each option changes the simulated points."""
    _, ref, _ = base_map
    doc = _run("empirical_map.py", [*EMPIRICAL, *_fill(_EMPIRICAL[option], files)],
               tmp_path / "o", "empirical_map.json")  # fmt: skip
    b0 = [p["b_sim_N_s_per_m"] for p in ref["points"]]
    b1 = [p["b_sim_N_s_per_m"] for p in doc["points"]]
    assert len(b0) != len(b1) or not np.allclose(b0, b1, rtol=0, atol=1e-9), option
