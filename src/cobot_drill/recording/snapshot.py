"""Screenshots of a recording in the real Rerun viewer, headless (``rerun --headless`` driven by
its viewer-control API) at chosen times; PNG in window pixels (docs/recording.md)."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pyarrow as pa
import rerun_cli
from rerun.chunk import RrdReader
from rerun.experimental import ViewerClient

from cobot_drill.errors import InputError, RunError
from cobot_drill.recording.blueprint import TIMELINE
from cobot_drill.run.converters import check_new_folder, check_recording_file
from cobot_drill.run.quantities import SNAPSHOT_WINDOW, WINDOW_SIDE

#: Captures per moment at most while waiting for two identical ones.
SETTLE_SHOTS = 8
#: Seconds to wait for the viewer to start and answer.
START_TIMEOUT_S = 60.0
#: The viewer shows start-up notifications (top right) for a few seconds: no capture before [s].
NOTIFICATIONS_S = 6.0


class SnapshotError(RunError):
    """The viewer could not be started or did not render."""


@dataclasses.dataclass(frozen=True)
class RecordingSpan:
    """The time range of a recording's :data:`~.blueprint.TIMELINE` [s]."""

    start_s: float
    end_s: float


def recording_span(path: str | Path) -> RecordingSpan:
    """The ``sim_time`` range of an ``.rrd``, read without a viewer (InputError: unreadable)."""
    p = check_recording_file(path)
    lo, hi = None, None
    try:
        for ch in RrdReader(p).stream():
            rb = ch.to_record_batch()
            if TIMELINE in rb.schema.names:
                t = rb.column(TIMELINE).cast(pa.int64()).to_numpy(zero_copy_only=False)
                if len(t):
                    lo = t.min() if lo is None else min(lo, t.min())
                    hi = t.max() if hi is None else max(hi, t.max())
    except Exception as exc:  # the reader raises plain exceptions on malformed files
        raise InputError(f"{p}: not a readable Rerun recording ({exc})") from None
    if lo is None:
        raise InputError(f"{p}: the recording has no {TIMELINE!r} timeline")
    return RecordingSpan(float(lo) * 1e-9, float(hi) * 1e-9)


def check_times(times_s: Sequence[float], span: RecordingSpan) -> tuple[float, ...]:
    """The moments as floats, InputError unless there is one and all lie within ``span``."""
    if not times_s:
        raise InputError("give at least one moment (--at SECONDS ...)")
    out = []
    for t in times_s:
        t = float(t)
        if not (span.start_s <= t <= span.end_s):  # also rejects NaN
            raise InputError(
                f"--at {t:g} s is outside the recording's {TIMELINE} range "
                f"{span.start_s:g} .. {span.end_s:g} s"
            )
        out.append(t)
    return tuple(out)


def snapshot_name(t_s: float) -> str:
    """File name of the screenshot at ``t_s`` [s], e.g. ``t006.000s.png`` (sorts by time)."""
    return f"t{t_s:07.3f}s.png".replace("-", "m")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rerun_binary() -> str:
    exe = Path(rerun_cli.__file__).parent / "rerun"
    if not exe.exists():
        raise SnapshotError(f"the Rerun viewer binary is missing ({exe}); reinstall rerun-sdk")
    return str(exe)


@contextlib.contextmanager
def headless_viewer(
    window: tuple[int, int] = SNAPSHOT_WINDOW, log_path: Path | None = None
) -> Iterator:
    """A headless Rerun viewer (own process group, SIGTERM then SIGKILL at the end) on a free
    loopback port; yields a connected ``ViewerClient``. SnapshotError: it exited (no Vulkan
    adapter) or did not answer within :data:`START_TIMEOUT_S`."""
    port = _free_port()
    log = open(log_path or os.devnull, "wb")  # closed below
    cmd = [_rerun_binary(), "--headless", "--bind", "127.0.0.1", "--port", str(port)]
    cmd += ["--window-size", f"{window[0]}x{window[1]}", "--hide-welcome-screen"]
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    proc = subprocess.Popen(
        cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env
    )
    try:
        client = None
        deadline = time.monotonic() + START_TIMEOUT_S
        while client is None:
            if proc.poll() is not None:
                raise SnapshotError(
                    f"the Rerun viewer exited at start (status {proc.returncode}); it needs a "
                    "Vulkan adapter (without a GPU: apt-get install mesa-vulkan-drivers)"
                )
            try:
                c = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                c.get_state()
                client = c
            except Exception:
                if time.monotonic() > deadline:
                    raise SnapshotError(
                        f"the Rerun viewer did not answer within {START_TIMEOUT_S:g} s"
                    ) from None
                time.sleep(0.25)
        yield client
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        log.close()


def _viewer_failure(log: Path, exc: BaseException) -> str:
    """The viewer's panic message from its log, else the client's error."""
    try:
        for line in log.read_text(errors="replace").splitlines():
            if "panicked at" in line:
                return line.split("panicked at", 1)[1].strip(" :'")
    except OSError:
        pass
    return str(exc)


def _settled_screenshot(client) -> bytes:
    last = client.take_screenshot()
    for _ in range(SETTLE_SHOTS - 1):
        png = client.take_screenshot()
        if png == last:
            return png
        last = png
    return last


def _open(client, path: Path) -> None:
    client.open(str(path))
    deadline = time.monotonic() + START_TIMEOUT_S
    while client.get_state().loading:
        if time.monotonic() > deadline:
            raise SnapshotError(f"the viewer did not finish loading {path}")
        time.sleep(0.2)


def render_snapshots(
    rrd: str | Path,
    times_s: Sequence[float],
    out_dir: str | Path,
    *,
    window: tuple[int, int] = SNAPSHOT_WINDOW,
) -> list[Path]:
    """PNGs of ``rrd`` at ``times_s`` [s of sim_time], ``out_dir/<snapshot_name(t)>`` in that order,
    in the new ``out_dir`` (with ``viewer.log``; renamed to it once complete). InputError: bad file,
    moment or ``out_dir``; SnapshotError: the viewer."""
    rrd = Path(rrd).resolve()
    out_dir = check_new_folder(out_dir)
    times = check_times(times_s, recording_span(rrd))
    w, h = window
    if not (WINDOW_SIDE.within(w) and WINDOW_SIDE.within(h)):
        raise InputError(f"window {w}x{h} px outside {WINDOW_SIDE.lo}..{WINDOW_SIDE.hi} px")
    try:  # before the viewer starts: a folder that cannot be written is bad input
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    except OSError as exc:
        raise InputError(
            f"--out {out_dir}: cannot create a folder in {out_dir.parent} "
            f"({exc.strerror or exc}); choose a writable place"
        ) from None
    log = tmp / "viewer.log"
    try:
        t_start = time.monotonic()
        with headless_viewer(window, log) as client:
            try:
                _open(client, rrd)
                time.sleep(max(0.0, NOTIFICATIONS_S - (time.monotonic() - t_start)))
                for t in times:
                    client.set_time(TIMELINE, duration=t, play_state="paused")
                    (tmp / snapshot_name(t)).write_bytes(_settled_screenshot(client))
            except (ConnectionError, RuntimeError, TimeoutError) as exc:
                raise SnapshotError(
                    f"the Rerun viewer failed: {_viewer_failure(log, exc)}"
                ) from exc
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp)
        raise
    return [out_dir / snapshot_name(t) for t in times]
