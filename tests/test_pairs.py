"""A researcher's own pairs (``--pair M,B``) on the maps and beside the sets (issue 19, item 6):
each script writes the pair's entry into its JSON, marks it, prints it in its console table, and
refuses a bad pair with one line and exit status 2 before any work."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--n-m", "8", "--n-b", "8"]
#: One mass, one corner, the shortest episodes the fit allows: the cheapest empirical map.
EMPIRICAL = ["--n-m", "1", "--m-min", "50", "--corner", "0,0", "--duration", "6.1",
             "--robot", "iiwa7"]  # fmt: skip


def _main(script: str):
    spec = importlib.util.spec_from_file_location(f"pairs_{script[:-3]}", ROOT / "scripts" / script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


def _row(text: str, name: str) -> str:
    rows = [line for line in text.splitlines() if line.startswith(f"{name} ")]
    assert len(rows) == 1, (name, text)
    return rows[0]


@pytest.mark.parametrize(
    ("script", "extra", "doc_name"),
    [
        ("stability_map.py", ["--n-robust", "0"], "stability_map.json"),
        ("transparency_map.py", [], "transparency_map.json"),
    ],
)
def test_map_reports_and_prints_the_pairs(tmp_path, capsys, script, extra, doc_name) -> None:
    out = tmp_path / "map"
    args = [*TINY, *extra, "--pair", "35,1100", "--pair", "10,300", "--pair", "35,1100"]
    assert _main(script)([*args, "--out", str(out)]) == 0
    doc = json.loads((out / doc_name).read_text())
    assert list(doc["pairs"]) == ["35,1100", "10,300"]  # in the order given, duplicates once
    assert doc["configuration"]["pairs"]["35,1100"] == {"m_kg": 35.0, "b_N_s_per_m": 1100.0}
    own, low = doc["pairs"]["35,1100"], doc["pairs"]["10,300"]
    assert own["continuous"]["robust"] is True and low["continuous"]["robust"] is False
    assert own["continuous"]["b_min_robust_N_s_per_m"] < 1100.0
    assert low["continuous"]["worst_case_gain_margin_db"] < 0.0 < own["cost"]
    text = capsys.readouterr().out
    for name in ("I", "II", "III"):
        assert _row(text, name)
    row = _row(text, "35,1100")
    assert "yes" in row and f"{own['cost']:.2f}" in row
    assert f"{own['continuous']['worst_case_gain_margin_db']:+.2f}" in row
    assert " NO " in _row(text, "10,300")


def test_empirical_map_says_where_a_pair_lies(tmp_path, capsys) -> None:
    """At the searched mass a pair above the simulated boundary is "above", one below it is not,
    and one at a mass that was not searched has no verdict (and says why)."""
    out = tmp_path / "em"
    pairs = ["--pair", "50,900", "--pair", "50,500", "--pair", "10,800"]
    assert _main("empirical_map.py")([*EMPIRICAL, *pairs, "--out", str(out)]) == 0
    doc = json.loads((out / "empirical_map.json").read_text())
    b_sim = doc["points"][0]["b_sim_N_s_per_m"]
    assert 500.0 < b_sim < 900.0
    above, below, elsewhere = (doc["pairs"][n] for n in ("50,900", "50,500", "10,800"))
    assert above["corners"][0]["b_sim_N_s_per_m"] == pytest.approx(b_sim)
    assert above["above_everywhere"] is True and below["above_everywhere"] is False
    assert elsewhere["above_everywhere"] is None
    assert "not the one mass searched" in elsewhere["corners"][0]["note"]
    assert doc["sets"]["III"]["corners"][0]["above"] is True  # III is at m = 50 kg, b = 900
    assert {"configuration", "provenance"} <= set(doc)
    text = capsys.readouterr().out
    assert _row(text, "50,900").endswith("| yes")
    assert _row(text, "50,500").endswith("| NO")
    assert "n/a: m = 10 kg is not the one mass searched" in _row(text, "10,800")
    assert (out / "empirical_map.png").stat().st_size > 0


def test_compare_sets_runs_the_pair_beside_the_sets(tmp_path, capsys) -> None:
    out = tmp_path / "cs"
    assert _main("compare_sets.py")(["--reps", "1", "--pair", "35,1100", "--out", str(out)]) == 0
    doc = json.loads((out / "findings.json").read_text())
    assert list(doc["measured"]) == ["I", "II", "III", "35,1100"]
    assert list(doc["prediction"]) == ["I", "II", "III", "35,1100"]
    verdicts = doc["prediction"]["35,1100"]["verdicts"]  # the scenario's own prediction
    assert [v["robust_over_operator_bounds"] for v in verdicts] == [True, True, True]
    assert doc["prediction"]["35,1100"]["scenario"]["k_eq_N_per_m"] == 17000.0
    m = doc["measured"]["35,1100"]
    assert m["trials"] == 1 and m["A_V_se_m_per_s"] is None  # no spread from one trial
    summary = json.loads((out / "pair_35_1100" / "summary.json").read_text())
    assert summary["m_kg"] == 35.0 and summary["b_N_s_per_m"] == 1100.0
    assert doc["configuration"]["pairs"] == {"35,1100": {"m_kg": 35.0, "b_N_s_per_m": 1100.0}}
    assert doc["provenance"]["packages"]["mujoco"]
    # the paper's findings are judged on its sets only
    assert all("35,1100" not in f["detail"] for f in doc["findings"])
    text = capsys.readouterr().out
    rows = [line for line in text.splitlines() if line.startswith("35,1100 ")]
    assert len(rows) == 2  # the prediction and the measurement
    assert f"{m['A_V_mean_m_per_s'] * 1e3:.3f}" in rows[1]
    assert (out / "bars.png").stat().st_size > 0


@pytest.mark.parametrize(
    "script", ["stability_map.py", "transparency_map.py", "empirical_map.py", "compare_sets.py"]
)
@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("35", "argument --pair: pair '35' must be 'm,b'"),
        ("0,1100", "argument --pair: m 0 is outside the allowed range"),
        ("35,nan", "argument --pair: b nan is outside the allowed range"),
        ("35,1100,2", "must be 'm,b'"),
    ],
)
def test_bad_pair_exits_2(tmp_path, capsys, script, value, match) -> None:
    out = tmp_path / "out"
    assert _main(script)(["--pair", "35,1100", f"--pair={value}", "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{script}: error: "), lines
    assert match in lines[0]
    assert not out.exists()
