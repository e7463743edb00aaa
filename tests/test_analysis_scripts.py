"""The map scripts end to end (subprocess): JSON keys, figures, exit status 2 on bad input."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--n-m", "12", "--n-b", "12"]


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), *args],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def test_stability_map_json(tmp_path) -> None:
    out = tmp_path / "s"
    r = _run("stability_map.py", *SMALL, "--n-robust", "4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    text = (out / "stability_map.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    d = json.loads(text)
    assert {"k_eq", "m", "b", "corners", "robust_b_min", "sets", "discrete", "robustness"} <= set(d)
    assert d["k_eq"] == 17000.0 and len(d["corners"]) == 4
    c = d["corners"][0]
    assert {"m_eq", "b_eq", "stable", "b_min"} <= set(c)
    assert len(c["stable"]) == 12 and len(c["stable"][0]) == 12
    assert set(d["sets"]) == {"I", "II", "III"}
    for s in d["sets"].values():
        assert {"m", "b", "robust", "b_min_robust", "cost"} <= set(s) and s["robust"] is True
    for name in ("stability_map.png", "stability_continuous_vs_sampled.png", "robustness_map.png"):
        assert (out / name).stat().st_size > 0


def test_transparency_map_json(tmp_path) -> None:
    out = tmp_path / "t"
    r = _run("transparency_map.py", *SMALL, "--out", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads((out / "transparency_map.json").read_text())
    assert {"k_eq", "m", "b", "cost", "allowable", "sets"} <= set(d)
    assert any(
        v is None for row in d["allowable"] for v in row
    )  # unstable points are null, not NaN
    assert (out / "cost_map.png").exists() and (out / "allowable_map.png").exists()


def _main(script: str):
    spec = importlib.util.spec_from_file_location(script[:-3], ROOT / "scripts" / script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main


@pytest.mark.parametrize(
    ("script", "args", "match"),
    [
        ("stability_map.py", ["--keq", "-1"], "k_eq = -1.0 must be finite and > 0"),
        ("transparency_map.py", ["--plant", "/nonexistent.json"], "not found"),
    ],
)
def test_bad_input_exit_2_subprocess(tmp_path, script: str, args: list[str], match: str) -> None:
    out = tmp_path / "out"
    r = _run(script, *args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    ("script", "args", "match"),
    [
        ("stability_map.py", ["--keq", "nan"], "k_eq = nan"),
        ("stability_map.py", ["--n-m", "1"], "n_m = 1 must be an integer >= 2"),
        ("stability_map.py", ["--b-min", "2000"], "inverted"),
        ("stability_map.py", ["--delay", "-1"], "delay_samples"),
        ("stability_map.py", ["--plant", "/nonexistent/identification.json"], "not found"),
        ("transparency_map.py", ["--m-max", "0"], "m_max = 0.0 must be > 0"),
        ("stability_map.py", ["--admittance", "euler"], "admittance_method"),
    ],
)
def test_bad_input_exit_2_in_process(tmp_path, capsys, script, args, match) -> None:
    out = tmp_path / "out"
    assert _main(script)([*args, "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0]
    assert not out.exists()


def test_refuses_to_overwrite(tmp_path, capsys) -> None:
    (tmp_path / "x.txt").write_text("earlier run")
    assert _main("stability_map.py")([*SMALL, "--out", str(tmp_path)]) == 2
    assert "not empty" in capsys.readouterr().err


def test_analysis_settings_file_drives_the_map(tmp_path):
    """[bounds] and [discrete] of the settings file reach the map (not only the sets' report)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "scenarios" / "analysis.toml").read_text()
    cfg = tmp_path / "analysis_heavy.toml"
    cfg.write_text(text.replace("m_h_max = 5.0", "m_h_max = 8.0").replace(
        "delay_samples = 0", "delay_samples = 2"))  # fmt: skip
    out = tmp_path / "map"
    r = subprocess.run(
        [sys.executable, str(root / "scripts" / "stability_map.py"), "--config", str(cfg),
         "--n-m", "12", "--n-b", "12", "--n-robust", "0", "--out", str(out)],
        capture_output=True, text=True, cwd="/",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "stability_map.json").read_text())
    assert sorted({c["m_eq"] for c in doc["corners"]}) == [0.0, 8.0]
    assert doc["discrete"]["delay_samples"] == 2
