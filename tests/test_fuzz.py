"""Property-based fuzzing of every input the scripts take, in-process (no simulation runs).

* The scripts' command lines: any argv is either accepted - every input then checked and valid
  before the work starts (the work itself is replaced by a sentinel) - or rejected with exit
  status 2, one line on stderr that starts with ``prog: error:``, and no output folder.
* The option converters: a value is accepted within its stated bounds, finite, or rejected.
* The scenario loaders (TOML and JSON files mutated from the shipped ones): a file is either
  loaded into finite values or rejected with one :class:`~cobot_drill.errors.InputError` line
  that names the file - never another exception.

The default variant is deterministic and small (CI, seconds); ``-m slow`` runs a longer fuzz.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import io
import json
import math
import os
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from cobot_drill.analysis import load_analysis_config, load_plant
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.errors import InputError
from cobot_drill.experiments.trial import load_trial_config
from cobot_drill.resources import scenarios_dir
from cobot_drill.run import cli, interrupts
from cobot_drill.validation.scenarios import load_fault_scenario
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

ROOT = Path(__file__).resolve().parents[1]

_COMMON = {
    "deadline": None,
    "database": None,
    "report_multiple_bugs": False,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
#: CI: deterministic, small, no shrinking (a failure shows the example as generated).
FAST = settings(max_examples=20, derandomize=True, phases=[Phase.generate], **_COMMON)
#: ``-m slow``: random, longer, shrunk to a small example.
LONG = settings(max_examples=400, **_COMMON)


class ReachedWork(BaseException):
    """Raised where a script's work would start: every input was accepted and checked."""


def _reached(*args: Any, **kw: Any) -> Any:
    raise ReachedWork


class _NoRunDir:
    create = staticmethod(_reached)


#: Per script: the names in its module replaced by the sentinel (where the work starts).
SCRIPTS: dict[str, tuple[str, ...]] = {
    "run_drill.py": ("scenario_models", "RunDir"),
    "compare_sets.py": ("scenario_models", "RunDir"),
    "identify.py": ("RunDir",),
    "stability_map.py": ("RunDir",),
    "transparency_map.py": ("RunDir",),
    "empirical_map.py": ("RunDir",),
    "run_faults.py": ("load_robot", "RunDir"),
    "reproduce_paper.py": ("RunDir",),
    "show_model.py": ("tcp_stiffness", "model_tip_stiffness"),
    "bench_identify.py": ("run_sweep",),
    "bench_maps.py": ("closed_loop", "vector_map"),
    "bench_empirical.py": ("BatchEpisodeSim",),
}

_MODULES: dict[str, Any] = {}


def _module(script: str) -> Any:
    if script not in _MODULES:
        spec = importlib.util.spec_from_file_location(
            f"fuzz_{script[:-3]}", ROOT / "scripts" / script
        )
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _MODULES[script] = mod
    return _MODULES[script]


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    """A working directory with the files a fuzzed option may name."""
    d = tmp_path_factory.mktemp("fuzz")
    (d / "empty_dir").mkdir()
    (d / "full_dir").mkdir()
    (d / "full_dir" / "earlier.txt").write_text("an earlier result")
    (d / "afile").write_text("a file")
    (d / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (d / "empty.toml").write_text("# nothing\n")
    (d / "broken.toml").write_text("[human\nm_h = \n")
    (d / "not_json.json").write_text("{'G': ")
    (d / "tiny_g.json").write_text(json.dumps({"G": {"num": [1e-300], "den": [1.0, 2.0]}}))
    old = Path.cwd()
    os.chdir(d)
    try:
        yield d
    finally:
        os.chdir(old)


# --- values --------------------------------------------------------------------------------
_SPECIAL = [
    "", " ", "nan", "-nan", "NaN", "inf", "-inf", "1e300", "-1e300", "1e-300", "-1e-300", "0",
    "-0", "-1", "1", "2", "3", "40", "1e6", "1e9", "0x1f", "1_000", "1e", "abc", "1,2", "0,0",
    "5,41", "1e300,0", "nan,1", "2,4,6", "2,9", "0,1,2", "nom", "auto", "paper", "model", "I",
    "II", "IV", "local", "process", "thread", "tustin", "euler", "iiwa7", "panda", "ur5",
    "human", "trial", "strand_board", "oak", "release", "command_latency", "XYZ", "a\nb", "\t",
    "empty_dir", "full_dir", "afile", "afile/sub", "/proc/x", "new_out", "deep/new/out",
    "binary.toml", "empty.toml", "broken.toml", "not_json.json", "tiny_g.json", "none.toml",
    "/nonexistent/x.toml", "../outside", "human.txt", "./human",
]  # fmt: skip


def _bounds_values(conv: Any) -> list[str]:
    """Values at and just beyond a converter's bounds."""
    if isinstance(conv, cli.Real):
        out = []
        for x in (conv.lo, conv.hi):
            out += [repr(x), repr(np.nextafter(x, -np.inf)), repr(np.nextafter(x, np.inf))]
        return out
    if isinstance(conv, cli.Integer):
        return [str(v) for v in (conv.lo - 1, conv.lo, conv.hi, conv.hi + 1, 0)]
    if isinstance(conv, cli.Vector):
        parts = [_bounds_values(r) for _, r in conv.parts]
        return [",".join(p[i % len(p)] for p in parts) for i in range(6)]
    return []


def _valid(conv: Any) -> st.SearchStrategy[str] | None:
    """Values a converter accepts (so that deeper checks are reached too)."""
    if isinstance(conv, cli.Real):
        return st.floats(conv.lo, conv.hi, exclude_min=conv.lo_open, exclude_max=conv.hi_open).map(
            repr
        )
    if isinstance(conv, cli.Integer):
        return st.integers(conv.lo, min(conv.hi, conv.lo + 1000)).map(str)
    if isinstance(conv, cli.Vector):
        return st.tuples(*(_valid(r) for _, r in conv.parts)).map(",".join)
    if isinstance(conv, cli.Text) and conv.choices:
        return st.sampled_from(conv.choices)
    if isinstance(conv, cli.OutFolder):
        return st.sampled_from(["new_out", "empty_dir", "deep/new/out"])
    if isinstance(conv, cli.PlantSpec):
        return st.sampled_from(["paper", "model"])
    if isinstance(conv, cli.Scenario):
        return st.sampled_from(["human", "trial", "analysis", "release", "joint_dynamics"])
    return None


def _value(conv: Any) -> st.SearchStrategy[str]:
    options = [
        st.sampled_from(_SPECIAL),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(min_value=-(10**25), max_value=10**25).map(str),
        st.text(max_size=10),
        st.lists(st.floats(allow_nan=False, width=32).map(repr), max_size=8).map(",".join),
    ]
    edges = _bounds_values(conv)
    if edges:
        options.append(st.sampled_from(edges))
    valid = _valid(conv)
    if valid is not None:
        options += [valid] * len(options)  # half the draws within the bounds
    return st.one_of(options)


#: Command lines a fuzzed one may start from (so that the fuzzed options meet valid ones).
_BASES: dict[str, list[list[str]]] = {
    "run_drill.py": [["--set", "II", "--no-rerun"], ["--m", "20", "--b", "900"]],
}


def _argv(script: str, parser: cli.Parser, data: st.DataObject) -> list[str]:
    actions = [a for a in parser._actions if a.dest != "help"]
    chosen = data.draw(st.lists(st.sampled_from(actions), max_size=3, unique_by=id), label="opts")
    argv: list[str] = data.draw(st.sampled_from([[], *_BASES.get(script, [])]), label="base")
    for a in chosen:
        if not a.option_strings:  # a positional
            argv += data.draw(st.lists(_value(a.type), max_size=2), label=a.dest)
            continue
        flag = data.draw(st.sampled_from(a.option_strings), label="flag")
        if a.nargs == 0:
            argv.append(flag)
            continue
        value = data.draw(_value(a.type), label=a.dest)
        if data.draw(st.booleans(), label="joined") or value.startswith("-"):
            argv.append(f"{flag}={value}")
        else:
            argv += [flag, value]
    return argv


def _within(conv: Any, value: Any) -> bool:
    if value is None:
        return True
    if isinstance(conv, cli.Real):
        return math.isfinite(value) and conv.lo <= value <= conv.hi
    if isinstance(conv, cli.Integer):
        off = value == 0 and conv.zero is not None
        return isinstance(value, int) and (off or conv.lo <= value <= conv.hi)
    if isinstance(conv, cli.Vector):
        if isinstance(value, list):  # an append option
            return all(_within(conv, v) for v in value)
        return all(_within(r, v) for (_, r), v in zip(conv.parts, value, strict=True))
    return True


def _check_script(script: str, data: st.DataObject, sandbox: Path) -> None:
    mod = _module(script)
    parser = mod.main.parser()
    argv = _argv(script, parser, data)
    before = sorted(p.name for p in sandbox.iterdir())
    err = io.StringIO()
    patches = [
        mock.patch.object(mod, name, _NoRunDir if name == "RunDir" else _reached)
        for name in SCRIPTS[script]
    ]
    interrupts.reset_interrupt()
    with contextlib.ExitStack() as stack:
        for p in patches:
            stack.enter_context(p)
        stack.enter_context(contextlib.redirect_stderr(err))
        stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
        try:
            rc = mod.main(argv)
        except ReachedWork:
            rc = None
    lines = err.getvalue().strip().splitlines()
    event("accepted: the work would start" if rc is None else f"exit status {rc}")
    if rc is None:  # accepted: every bounded option within its bounds
        ns = parser.parse_args(argv)
        for a in parser._actions:
            assert _within(a.type, getattr(ns, a.dest, None)), (argv, a.dest)
    else:
        assert rc == 2, (argv, rc, err.getvalue())
        assert len(lines) == 1, (argv, lines)
        assert lines[0].startswith(f"{script}: error: "), (argv, lines)
    assert sorted(p.name for p in sandbox.iterdir()) == before, argv  # nothing written


@pytest.mark.parametrize("script", sorted(SCRIPTS))
@FAST
@given(data=st.data())
def test_script_command_lines(sandbox, script, data):
    _check_script(script, data, sandbox)


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(SCRIPTS))
@LONG
@given(data=st.data())
def test_script_command_lines_long(sandbox, script, data):
    _check_script(script, data, sandbox)


def test_every_option_states_its_bounds():
    """Each numeric option's help says what is allowed (from its converter)."""
    for script in SCRIPTS:
        parser = _module(script).main.parser()
        for a in parser._actions:
            if isinstance(a.type, (cli.Real, cli.Integer, cli.Vector)):
                assert "allowed:" in (a.help or ""), (script, a.dest)


# --- converters ----------------------------------------------------------------------------
_CONVERTERS = [
    cli.real(0.01, 1000.0, "kg"),
    cli.real(0.0, 500.0, "Hz", lo_open=True, hi_open=True),
    cli.integer(2, 500),
    cli.count_or_off(2, 200),
    cli.seed(),
    cli.workers(),
    cli.vector(("m", cli.real(0.0, 50.0, "kg")), ("b", cli.real(0.0, 1e3, "N*s/m"))),
]


def _check_converter(i: int, text: str) -> None:
    conv = _CONVERTERS[i]
    try:
        value = conv(text)
    except Exception as exc:
        assert type(exc).__name__ == "ArgumentTypeError", (text, exc)
        assert "\n" not in str(exc)
        return
    assert _within(conv, value), (text, value)


@FAST
@given(i=st.integers(0, len(_CONVERTERS) - 1), text=_value(None))
def test_converters(i, text):
    _check_converter(i, text)


@pytest.mark.slow
@LONG
@given(i=st.integers(0, len(_CONVERTERS) - 1), text=_value(None))
def test_converters_long(i, text):
    _check_converter(i, text)


# --- scenario loaders ----------------------------------------------------------------------
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict[str, Any], prefix: str = "") -> str:
    """A small TOML writer for the scenario files' shapes (tables of scalars and arrays)."""
    scalars = {k: v for k, v in doc.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in doc.items() if isinstance(v, dict)}
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in scalars.items()]
    for k, v in tables.items():
        name = f"{prefix}{json.dumps(k)}"
        lines.append(f"\n[{name}]")
        lines.append(to_toml(v, f"{name}."))
    return "\n".join(lines)


_SCALARS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e300, -1e300, 1e-300, 2.0**63, 5e5]),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.booleans(),
    st.text(max_size=8),
)
_VALUES = st.one_of(
    _SCALARS,
    st.lists(_SCALARS, max_size=4),
    st.dictionaries(st.text(max_size=4), _SCALARS, max_size=2),
)


def _mutate(doc: dict[str, Any], data: st.DataObject) -> dict[str, Any]:
    """Change, remove or add a few keys anywhere in ``doc``."""
    doc = json.loads(json.dumps(doc))
    for _ in range(data.draw(st.integers(1, 3), label="n")):
        table = doc
        while True:
            subs = [k for k, v in table.items() if isinstance(v, dict)]
            if not subs or data.draw(st.booleans(), label="stop"):
                break
            table = table[data.draw(st.sampled_from(subs), label="table")]
        keys = sorted(table)
        action = data.draw(st.sampled_from(["set", "set", "drop", "add"]), label="action")
        if action == "set" and keys:
            table[data.draw(st.sampled_from(keys), label="key")] = data.draw(_VALUES, label="v")
        elif action == "drop" and keys:
            del table[data.draw(st.sampled_from(keys), label="key")]
        else:
            table[data.draw(st.text(min_size=1, max_size=6), label="new")] = data.draw(_VALUES)
    return doc


def _finite(obj: Any) -> bool:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return all(_finite(getattr(obj, f.name)) for f in dataclasses.fields(obj))
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, (tuple, list)):
        return all(_finite(x) for x in obj)
    if isinstance(obj, dict):
        return all(_finite(x) for x in obj.values())
    if isinstance(obj, np.ndarray) and obj.dtype.kind == "f":
        return bool(np.all(np.isfinite(obj)))
    return True


def _loaders() -> dict[str, tuple[str, str, Callable[[Path], Any]]]:
    return {
        "human": ("human.toml", ".toml", lambda p: load_human(str(p))),
        "trial": ("trial.toml", ".toml", lambda p: load_trial_config(str(p))),
        "analysis": ("analysis.toml", ".toml", load_analysis_config),
        "fault": ("faults/release.toml", ".toml", load_fault_scenario),
        "joint_dynamics": ("joint_dynamics.toml", ".toml", load_joint_dynamics),
        "sets": ("paper_sets.toml", ".toml", load_sets),
        "materials": ("materials.toml", ".toml", lambda p: load_material("strand_board", str(p))),
        "plant": ("", ".json", load_plant),
    }


_PLANT = {
    "2": {"num": [25.69, 749.3], "den": [1.0, 29.04, 752.7]},
    "G": {"num": [-4.871, -142.1], "den": [1.0, 29.04, 752.7], "k": {"2": -0.1896}},
}


def _check_loader(name: str, data: st.DataObject, folder: Path) -> None:
    source, suffix, load = _loaders()[name]
    if suffix == ".json":
        doc = _mutate(_PLANT, data)
        text = json.dumps(doc)
    else:
        doc = _mutate(tomllib.loads((scenarios_dir() / source).read_text()), data)
        text = to_toml(doc)
    with tempfile.NamedTemporaryFile("w", suffix=suffix, dir=folder, delete=False) as fh:
        fh.write(text)
    path = Path(fh.name)
    try:
        try:
            obj = load(path)
        except InputError as exc:
            msg = str(exc)
            assert "\n" not in msg, (text, msg)
            # names the file (or the file it refers to, which is missing)
            assert path.name in msg or "scenario file not found" in msg, (text, msg)
            return
        assert _finite(obj), (text, obj)
    finally:
        path.unlink()


@pytest.mark.parametrize("name", sorted(_loaders()))
@FAST
@given(data=st.data())
def test_scenario_loaders(tmp_path_factory, name, data):
    _check_loader(name, data, tmp_path_factory.getbasetemp())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(_loaders()))
@LONG
@given(data=st.data())
def test_scenario_loaders_long(tmp_path_factory, name, data):
    _check_loader(name, data, tmp_path_factory.getbasetemp())
