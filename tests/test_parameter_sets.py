"""The paper's Table 1 sets, and bad parameter-set files."""

from __future__ import annotations

import pytest

from cobot_drill.control.parameter_sets import AdmittanceSet, get_set, load_sets
from cobot_drill.errors import ConfigError


def test_paper_table_1() -> None:
    sets = load_sets()
    assert list(sets) == ["I", "II", "III"]
    assert (sets["I"].m, sets["I"].b) == (20.0, 1500.0)
    assert (sets["II"].m, sets["II"].b) == (20.0, 900.0)
    assert (sets["III"].m, sets["III"].b) == (50.0, 900.0)
    assert get_set("II") == AdmittanceSet("II", 20.0, 900.0)


def test_unknown_set_lists_valid_names() -> None:
    with pytest.raises(ConfigError, match=r"unknown parameter set 'IV'; valid sets: I, II, III"):
        get_set("IV")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[sets.A]\nm = 0.0\nb = 900.0\n", r"\[sets\.A\]\.m = 0\.0 is outside"),
        ("[sets.A]\nm = 20.0\nb = -1.0\n", r"\[sets\.A\]\.b = -1\.0 is outside"),
        ("[sets.A]\nm = 20.0\nb = inf\n", r"\[sets\.A\]\.b = inf is outside"),
        ("[sets.A]\nm = 20.0\n", r"\[sets\.A\]\.b is missing"),
        ("[sets.A]\nm = 20.0\nb = 900.0\nk = 1.0\n", r"unknown key 'k'"),
        ("[sets.A]\nm = '20'\nb = 900.0\n", r"m must be a number"),
        ('[sets."a\\nb"]\nm = 20.0\nb = 900.0\n', r"set name 'a\\nb': letters, digits"),
        ("[sets]\nx = 0.0\n", r"sets\.x must be a table"),
        ("[other]\nx = 1\n", r"unknown table 'other'"),
        ("[sets]\n", r"at least one"),
        ("sets = 3\n", r"at least one"),
    ],
)
def test_bad_files(tmp_path, text: str, match: str) -> None:
    p = tmp_path / "sets.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_sets(p)


def test_missing_file(tmp_path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_sets(tmp_path / "nope.toml")


@pytest.mark.parametrize(("m", "b"), [(0.0, 1.0), (1.0, 0.0), (float("nan"), 1.0), (1.0, True)])
def test_dataclass_validates(m: float, b: float) -> None:
    with pytest.raises(ConfigError, match="set 'X'"):
        AdmittanceSet("X", m, b)
