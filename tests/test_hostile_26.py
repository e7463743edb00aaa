"""Hostile inputs of issue 26: each one clear line (first line of stderr), exit status 2 and
nothing written for the scripts; the library's own exception (an InputError) for the API;
Ctrl-C on snapshot.py: one line and 130."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cobot_drill.errors import ConfigError, InputError
from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]
_MODULES: dict[str, Any] = {}


def _module(script: str) -> Any:
    if script not in _MODULES:
        spec = importlib.util.spec_from_file_location(
            f"h26_{script[:-3]}", ROOT / "scripts" / script
        )
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _MODULES[script] = mod
    return _MODULES[script]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("hostile26")
    (d / "partial.toml").write_text("[ply]\nb_e = 50.0\ncut_rate = 6.8e-5\n")
    (d / "c300.toml").write_text("[controller]\nadmittance_rate_hz = 300.0\n")
    (d / "not_a_dir").write_text("a file where a folder would be")
    return d


_CASES = [
    # the controller file reaches the design tool, and is checked there
    ("design_admittance.py", ["--controller", "nope"], "not found"),
    ("design_admittance.py", ["--controller", "{d}/c300"], "admittance_rate_hz = 300 Hz must"),
    ("design_admittance.py", ["--delay", "-1"], "argument --delay: -1 is outside"),
    # a material states every physical parameter
    ("run_drill.py", ["--set", "II", "--material", "{d}/partial.toml"], "[ply].k_e is missing"),
    # --config is analysis settings; joint angles are --pose
    ("identify.py", ["--config", "0,1,2"], "unrecognized arguments: --config"),
    ("identify.py", ["--pose", "0,1,2"], "--pose '0,1,2': give 7 comma-separated joint angles"),
    # the episode's real minimum, stated by the option
    ("empirical_map.py", ["--duration", "4"], "--duration: 4 is outside the allowed range [6.02"),
    ("empirical_map.py", ["--duration", "6.0"], "allowed range [6.02, 120] s"),
]


@pytest.mark.parametrize(("script", "args", "match"), _CASES)
def test_script_one_line_exit_2_nothing_written(tmp_path, files, capsys, script, args, match):
    out = tmp_path / "out"
    argv = [a.format(d=files) for a in args] + ["--out", str(out)]
    with contextlib.redirect_stdout(io.StringIO()):
        rc = _module(script).main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and match in err[0], err
    assert not out.exists()


def _snapshot(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "snapshot.py"), *args],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD_S,
    )


@pytest.fixture(scope="module")
def tiny_rrd(tmp_path_factory) -> Path:
    import rerun as rr

    path = tmp_path_factory.mktemp("snap26") / "tiny.rrd"
    rec = rr.RecordingStream("test", recording_id="tiny26", send_properties=False)
    rec.save(path)
    rec.send_columns(
        "/x",
        indexes=[rr.TimeColumn("sim_time", duration=np.array([0, 500, 1000], "timedelta64[ms]"))],
        columns=rr.Scalars.columns(scalars=[0.0, 1.0, 2.0]),
    )
    rec.disconnect()
    return path


def test_snapshot_into_a_folder_it_cannot_create(tiny_rrd, files) -> None:
    out = files / "not_a_dir" / "shots"  # its parent is a file
    r = _snapshot(str(tiny_rrd), "--at", "0.5", "--out", str(out))
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1, r.stderr
    assert "cannot create a folder in" in err[0] and "Traceback" not in r.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_snapshot_into_a_read_only_folder(tiny_rrd, tmp_path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        r = _snapshot(str(tiny_rrd), "--at", "0.5", "--out", str(ro / "sub" / "shots"))
    finally:
        ro.chmod(0o700)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_snapshot_ctrl_c_one_line_130_no_folder(tiny_rrd, tmp_path, sig) -> None:
    """Ctrl-C or SIGTERM while the script waits for its viewer (a stand-in that never answers, so
    the test does not depend on this machine having a Vulkan adapter or on how fast it starts);
    the one line names the signal."""
    out, started = tmp_path / "shots", tmp_path / "viewer_started"
    viewer = tmp_path / "viewer"
    viewer.write_text(f"#!/bin/sh\ntouch {started}\nexec sleep 600\n")
    viewer.chmod(0o755)
    run = (
        "import runpy, sys; import cobot_drill.recording.snapshot as s; "
        f"s._rerun_binary = lambda: {str(viewer)!r}; sys.argv = sys.argv[1:]; "
        "runpy.run_path(sys.argv[0], run_name='__main__')"
    )
    argv = [str(ROOT / "scripts" / "snapshot.py"), str(tiny_rrd), "--at", "0.5", "--out", str(out)]
    p = subprocess.Popen(
        [sys.executable, "-c", run, *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + HANG_GUARD_S
    while not started.exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert started.exists(), p.communicate()[1]
    os.killpg(p.pid, sig)
    _, err = p.communicate(timeout=HANG_GUARD_S)
    lines = err.strip().splitlines()
    assert p.returncode == 130, err
    assert len(lines) == 1 and lines[0].startswith(f"snapshot.py: interrupted ({sig.name})"), err
    assert not out.exists() and not list(tmp_path.glob(".shots.*"))


def test_api_controller_of_the_wrong_type_is_an_input_error() -> None:
    from cobot_drill import load_controller_spec, load_human, predict

    with pytest.raises(ConfigError, match=r"controller: give the name or path .* not dict"):
        predict(20.0, 900.0, controller={"admittance_rate_hz": 250})
    with pytest.raises(ConfigError, match="not dict"):
        load_controller_spec({"admittance_rate_hz": 250})
    with pytest.raises(ConfigError, match="a scenario file is given by its name or path, not int"):
        load_human(3)


@pytest.mark.parametrize("bad", ["notanaxes", 3, object()])
def test_plot_functions_check_their_axes(bad) -> None:
    from cobot_drill import (
        Bounds,
        MapGrid,
        corners_from_bounds,
        load_sets,
        paper_plant,
        plot_field,
        plot_stability,
        plot_transparency,
        stability_map,
        transparency_map,
    )

    g = paper_plant()
    sm = stability_map(g, 17000.0, MapGrid(n_m=4, n_b=4), corners_from_bounds(Bounds()))
    sets = load_sets()
    with pytest.raises(InputError, match="ax must be a matplotlib Axes"):
        plot_stability(sm, sets, ax=bad)
    with pytest.raises(InputError, match="ax must be a matplotlib Axes"):
        plot_field(sm.m, sm.b, np.zeros((4, 4)), sets, ax=bad)
    with pytest.raises(InputError, match="axes must be 2 matplotlib Axes"):
        plot_transparency(transparency_map(g, sm), sets, axes=(bad, bad))


def test_set_figures_check_their_axes() -> None:
    from cobot_drill import plot_bars, plot_normalised_signals, plot_set_signals

    for f, n in ((plot_bars, 2), (plot_normalised_signals, 8), (plot_set_signals, 7)):
        with pytest.raises(InputError, match=f"axes must be {n} matplotlib Axes"):
            f([] if f is not plot_set_signals else None, axes="notanaxes")
