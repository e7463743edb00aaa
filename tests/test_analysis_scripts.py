"""The map scripts end to end (subprocess): JSON keys, figures, exit status 2 on bad input."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--n-m", "12", "--n-b", "12"]


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), *args],
        capture_output=True, text=True, timeout=HANG_GUARD_S,
    )  # fmt: skip


def test_stability_map_json(tmp_path) -> None:
    out = tmp_path / "s"
    r = _run("stability_map.py", *SMALL, "--n-robust", "4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    text = (out / "stability_map.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    d = json.loads(text)
    keys = {"k_eq_N_per_m", "m_kg", "b_N_s_per_m", "corners", "robust_b_min_N_s_per_m", "sets",
            "discrete", "robustness", "configuration", "provenance"}  # fmt: skip
    assert keys <= set(d)
    assert d["k_eq_N_per_m"] == 17000.0 and len(d["corners"]) == 4
    c = d["corners"][0]
    assert {"m_eq_kg", "b_eq_N_s_per_m", "stable", "b_min_N_s_per_m"} <= set(c)
    assert len(c["stable"]) == 12 and len(c["stable"][0]) == 12
    assert set(d["sets"]) == {"I", "II", "III"}
    for s in d["sets"].values():
        assert {"m_kg", "b_N_s_per_m", "continuous", "sampled", "cost"} <= set(s)
        assert s["continuous"]["robust"] is True and s["sampled"]["robust"] is True
    assert d["provenance"]["git_commit"] and d["provenance"]["packages"]["mujoco"]
    for name in ("stability_map.png", "stability_continuous_vs_sampled.png", "robustness_map.png"):
        assert (out / name).stat().st_size > 0


def test_transparency_map_json(tmp_path) -> None:
    out = tmp_path / "t"
    r = _run("transparency_map.py", *SMALL, "--out", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads((out / "transparency_map.json").read_text())
    assert {"k_eq_N_per_m", "m_kg", "b_N_s_per_m", "cost", "allowable", "sets"} <= set(d)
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
        ("stability_map.py", ["--keq", "-1"], "argument --keq: -1 is outside the allowed range"),
        ("transparency_map.py", ["--plant", "/nonexistent.json"], "not found"),
        ("stability_map.py", ["--out", "/proc/x"], "cannot create a folder in /proc"),
    ],
)
def test_bad_input_exit_2_subprocess(tmp_path, script: str, args: list[str], match: str) -> None:
    out = tmp_path / "out"
    r = _run(script, "--out", str(out), *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    ("script", "args", "match"),
    [
        ("stability_map.py", ["--keq", "nan"], "argument --keq: nan is outside"),
        ("stability_map.py", ["--keq", "1e300"], "argument --keq: 1e300 is outside"),
        ("transparency_map.py", ["--keq", "1e300"], "argument --keq: 1e300 is outside"),
        ("stability_map.py", ["--n-m", "1"], "argument --n-m: 1 is outside"),
        ("stability_map.py", ["--n-m", "100000000"], "argument --n-m: 100000000 is outside"),
        ("stability_map.py", ["--b-min", "2000"], "--b-min 2000 N*s/m must be below --b-max 1600"),
        ("stability_map.py", ["--delay", "-1"], "argument --delay: -1 is outside"),
        ("stability_map.py", ["--delay", "1000000"], "argument --delay: 1000000 is outside"),
        ("stability_map.py", ["--n-robust", "1"], "argument --n-robust: 1 is outside"),
        ("stability_map.py", ["--plant", "/nonexistent/identification.json"], "not found"),
        ("stability_map.py", ["--plant", "simulated"], "--plant: 'simulated' is not one of paper,"),
        ("transparency_map.py", ["--plant", "Paper"], "not one of paper, model, sim, nor an"),
        ("transparency_map.py", ["--m-max", "0"], "argument --m-max: 0 is outside"),
        ("stability_map.py", ["--admittance", "euler"], "'euler' is not one of backward_euler"),
        ("empirical_map.py", ["--workers", "1000000"], "argument --workers: 1000000 is outside"),
        ("empirical_map.py", ["--corner", "1e300,0"], "argument --corner: m_eq 1e300 is outside"),
        ("empirical_map.py", ["--corner", "5"], "corner '5' must be 'm_eq,b_eq'"),
        ("empirical_map.py", ["--backend", "dask"], "'dask' is not one of local, process, ray"),
        ("empirical_map.py", ["--duration", "0.6"], "outside the allowed range [6.02, 120] s"),
        ("empirical_map.py", ["--latency-ms", "500"], "argument --latency-ms: 500 is outside"),
        ("empirical_map.py", ["--m-min", "50", "--m-max", "20"], "must be below --m-max"),
        (
            "stability_map.py",
            ["--m-min", "50", "--m-max", "10"],
            "--m-min 50 kg must be below --m-max 10 kg",
        ),
        (
            "transparency_map.py",
            ["--b-min", "900", "--b-max", "900"],
            "--b-min 900 N*s/m must be below --b-max 900 N*s/m",
        ),
        ("empirical_map.py", ["--robot", "ur5"], "argument --robot: 'ur5' is not one of"),
    ],
)
def test_bad_input_exit_2_in_process(tmp_path, capsys, script, args, match) -> None:
    out = tmp_path / "out"
    assert _main(script)([*args, "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0]
    assert not out.exists()


def test_empirical_map_one_point(tmp_path) -> None:
    """One mass and corner of the simulated boundary: JSON and figure, nothing in the cwd."""
    out = tmp_path / "em"
    args = ["--n-m", "1", "--m-min", "50", "--corner", "0,0", "--duration", "7", "--out", str(out)]
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "empirical_map.py"), *args],
        capture_output=True, text=True, timeout=HANG_GUARD_S, cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "empirical_map.json").read_text())
    assert rep["summary"]["points"] == 1 and len(rep["points"]) == 1
    assert (out / "empirical_map.png").stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["em"]  # no MUJOCO_LOG.TXT in the cwd


def _plant_file(path: Path, num: list[float], den: list[float], joints: dict | None = None):
    doc = {"G": {"num": num, "den": den}} | (joints or {})
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("num", "den", "joints", "match"),
    [
        ([1e-300], [1.0, 2.0], None, "G: static gain 5e-301 is outside [0.5, 2]"),
        ([-2.0], [1.0, 2.0], None, "G: static gain -1 is outside"),
        (
            [2.0], [1.0, 2.0],
            {"2": {"num": [1.0, 2.0, 3.0, 4.0], "den": [1.0, 2.0]}},
            "T_2: numerator order 3 > denominator order 1",
        ),
    ],
)  # fmt: skip
def test_implausible_plant_file_is_rejected(tmp_path, capsys, num, den, joints, match) -> None:
    """A G or T_i that no servo has (improper, negative or vanishing static gain): exit 2."""
    plant = _plant_file(tmp_path / "identification.json", num, den, joints)
    for script in ("stability_map.py", "transparency_map.py"):
        out = tmp_path / "out"
        assert _main(script)(["--plant", str(plant), "--out", str(out)]) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and match in lines[0], lines
        assert not out.exists()


def test_empty_settings_file_is_rejected(tmp_path, capsys) -> None:
    empty = tmp_path / "analysis_empty.toml"
    empty.write_text("")
    assert _main("stability_map.py")(["--config", str(empty), "--out", str(tmp_path / "o")]) == 2
    assert "analysis_empty.toml: the analysis settings file is empty" in capsys.readouterr().err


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
    assert sorted({c["m_eq_kg"] for c in doc["corners"]}) == [0.0, 8.0]
    assert doc["discrete"]["delay_samples"] == 2


def test_stability_map_of_the_robot_as_simulated(tmp_path) -> None:
    """--plant sim (the README's command) maps the robot as simulated, checked like any G."""
    out = tmp_path / "sim"
    args = ["--plant", "sim", "--n-m", "4", "--n-b", "4", "--n-robust", "0", "--no-discrete"]
    assert _main("stability_map.py")([*args, "--out", str(out)]) == 0
    doc = json.loads((out / "stability_map.json").read_text())
    assert "as simulated" in json.dumps(doc["plant"])
