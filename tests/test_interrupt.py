"""Ctrl-C and SIGTERM at a few points of short runs: one line, exit status 130, no output folder
(complete or partial), never swallowed; also where the interruption lands in a long C call, in a
``__del__``, or reaches worker processes too."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]


def _start(cmd: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )  # fmt: skip


def _wait_for(p: subprocess.Popen, marker: str | None) -> list[str]:
    """Read stdout lines until one holds ``marker`` (None: read nothing)."""
    seen: list[str] = []
    while marker is not None:
        line = p.stdout.readline()
        if not line:
            raise AssertionError(f"the run ended before {marker!r}: {seen}")
        seen.append(line)
        if marker in line:
            break
    return seen


def _interrupt(
    cmd: list[str], cwd: Path, marker: str | None, after_s: float, sig=signal.SIGINT, group=False
) -> tuple[int, str]:
    with _start(cmd, cwd) as p:
        _wait_for(p, marker)
        time.sleep(after_s)
        if group:
            os.killpg(p.pid, sig)
        else:
            p.send_signal(sig)
        _, err = p.communicate(timeout=HANG_GUARD_S)
    return p.returncode, err


def _assert_interrupted(rc: int, err: str, prog: str, out: Path) -> None:
    lines = err.strip().splitlines()
    assert rc == 130, err
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: interrupted"), err
    assert not out.exists(), list(out.iterdir())
    assert not [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}")]


DRILL = [sys.executable, str(ROOT / "scripts" / "run_drill.py"), "--set", "II"]


@pytest.mark.parametrize(
    ("extra", "marker", "after_s", "sig"),
    [
        (["--no-rerun"], None, 0.2, signal.SIGINT),  # while importing
        (["--no-rerun"], None, 0.5, signal.SIGTERM),
        (["--no-rerun"], "running", 0.3, signal.SIGINT),  # in the first trial
        (["--no-rerun"], "trial 1/3", 0.5, signal.SIGINT),  # between trials, files half-made
        (["--no-rerun"], "running", 1.0, signal.SIGTERM),
        ([], "trial 1/3", 0.0, signal.SIGINT),  # while trial_00.rrd is written
    ],
)
def test_run_drill_interrupted(tmp_path, extra, marker, after_s, sig):
    out = tmp_path / "run"
    cmd = [*DRILL, "--reps", "3", *extra, "--out", str(out)]
    rc, err = _interrupt(cmd, tmp_path, marker, after_s, sig)
    _assert_interrupted(rc, err, "run_drill.py", out)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_worker_processes_and_process_group(tmp_path):
    """Ctrl-C in a terminal signals the whole process group: the identification's worker
    processes (running: a first result is in) must not each print a traceback, and none may
    outlive the run. (A worker that is still starting Python when the signal comes may print
    one: it has not imported the script that blocks the signal yet.)"""
    out = tmp_path / "ident"
    cmd = [sys.executable, str(ROOT / "scripts" / "identify.py"), "--workers", "2"]
    cmd += ["--joints", "2,4", "--nfreq", "4", "--fmin", "0.5", "--fmax", "1", "--periods", "50"]
    cmd += ["--multisine-below-hz", "0", "--out", str(out)]  # 8 runs of 50-100 s simulated
    rc, err = _interrupt(cmd, tmp_path, "runs measured", 0.2, group=True)
    _assert_interrupted(rc, err, "identify.py", out)


_PROGRAM = textwrap.dedent(
    """
    import os, sys, zlib
    from cobot_drill.run import cli
    from cobot_drill.run.outputs import RunDir

    class Slow:
        def __del__(self):  # an interruption landing here is swallowed by Python itself
            s = 0
            for i in range(20000):
                s += i

    def build():
        p = cli.Parser("prog.py")
        p.add_argument("--out", type=cli.out_folder())
        p.add_argument("--mode")
        return p

    @cli.script(build)
    def main(a):
        with RunDir.create("x", a.out) as run:
            run.write_text("half.txt", "...")
            print("started", flush=True)
            if a.mode == "c-call":  # a long C call that never looks at signals
                zlib.compress(os.urandom(50_000_000) * 4, 9)
            else:
                while True:
                    Slow()
            run.publish()
        return 0

    cli.run(main)
    """
)


@pytest.mark.parametrize("mode", ["c-call", "del"])
def test_interruption_is_never_lost(tmp_path, mode):
    """In a long call the watchdog ends the run; inside ``__del__`` (where Python would print
    "Exception ignored" and go on) the interruption is delivered again."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", _PROGRAM, "--out", str(out), "--mode", mode]
    rc, err = _interrupt(cmd, tmp_path, "started", 0.3)
    _assert_interrupted(rc, err, "prog.py", out)
    assert "Exception ignored" not in err
