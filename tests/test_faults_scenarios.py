"""Fault scenario files: strict loading, and each file run as a trial (set II; all sets: slow)."""

from __future__ import annotations

import pytest

from cobot_drill.errors import ConfigError
from cobot_drill.validation.scenarios import (
    fault_scenario_files,
    load_fault_scenario,
    run_fault_scenario,
)

FILES = fault_scenario_files()


def test_scenario_files_exist():
    names = {p.stem for p in FILES}
    assert {"release", "sensor_noise", "command_latency", "stiff_workpiece"} <= names


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('[scenario]\nsets = ["IV"]\n', r"bad.toml: \[scenario\].sets: unknown set 'IV'"),
        ("[scenario]\n[sensor]\nsigma = 1.0\n", r"bad.toml: \[sensor\]: unknown key 'sigma'"),
        ("[scenario]\n[command]\nlatency_ms = -1\n", r"\[command\].latency_ms = -1.0 is outside"),
        ("[scenario]\n[network]\n", r"bad.toml: unknown table 'network'"),
        ('[scenario]\nmaterial = "oak"\n', r"unknown material 'oak'"),
        ("[sensor]\n", r"bad.toml: missing table \[scenario\]"),
    ],
)
def test_bad_scenario_files(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_fault_scenario(p)


def _check(trials):
    for t in trials:
        assert t.finite, t
        assert t.final_depth_mm > 1.0, t  # it drilled


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_set_II(robot, path):
    sc = load_fault_scenario(path)
    trials = run_fault_scenario(robot, sc, only=("II",))
    _check(trials)
    if sc.name != "release":
        assert trials[0].safety_stop is None, trials[0]


def test_scenario_reproducible_from_seed(robot):
    sc = load_fault_scenario("command_jitter")
    a = run_fault_scenario(robot, sc, only=("I",))
    b = run_fault_scenario(robot, sc, only=("I",))
    assert a[0].digest == b[0].digest


@pytest.mark.slow
@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_all_sets(robot, path):
    _check(run_fault_scenario(robot, load_fault_scenario(path)))
