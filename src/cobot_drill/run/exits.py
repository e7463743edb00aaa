"""How a script ends: exit statuses 2/1/130, one line on stderr per outcome, Ctrl-C and SIGTERM
(:func:`script`, :func:`run`; docs/index.md, "Run folders, records and runners")."""

from __future__ import annotations

import _thread
import argparse
import contextlib
import functools
import multiprocessing
import os
import select
import signal
import socket
import sys
import threading
import time
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

from cobot_drill.errors import InputError, RunError
from cobot_drill.run import interrupts, mujoco_log, outputs

#: Exit statuses.
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def _one_line(text: str) -> str:
    return " ".join(str(text).split()) or "(no message)"


def _say(prog: str, text: str) -> None:
    print(f"{prog}: {_one_line(text)}", file=sys.stderr, flush=True)


def _interrupted_text(signum: int | None) -> str:
    removed, published = outputs.take_discarded()
    what = interrupts.signal_name(signum) if signum is not None else "SIGINT"
    parts = []
    if removed:
        parts.append(f"removed the incomplete {', '.join(map(str, removed))}")
    if published:
        parts.append(f"{', '.join(map(str, published))} was complete and is kept")
    return f"interrupted ({what}); " + ("; ".join(parts) or "nothing was written")


def _discard_all() -> None:
    for run in outputs.live_run_dirs():
        run.discard()


def guarded(prog: str, body: Callable[[], int | None]) -> int:
    """``body()``'s exit status, at most one line on stderr; a failure removes open run folders."""
    caught: list[warnings.WarningMessage] = []
    outputs.take_discarded()  # the message of an interruption names this run's folders only
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            rc = body()
            interrupts.check_interrupt()  # a KeyboardInterrupt swallowed on the way
        status = EXIT_OK if rc is None else int(rc)
    except (Exception, KeyboardInterrupt, SystemExit) as exc:
        if isinstance(exc, KeyboardInterrupt):
            interrupts.handling_interrupt.set()
        _discard_all()  # any failure: the open run folders go first
        if isinstance(exc, SystemExit):
            raise
        status = _report(prog, exc)
    if status != EXIT_BAD_INPUT:  # bad input: its one line only
        lines = (f"warning: {w.category.__name__}: {_one_line(str(w.message))}" for w in caught)
        for line in dict.fromkeys(lines):  # each once, in order
            print(line, file=sys.stderr)
    return status


def _report(prog: str, exc: BaseException) -> int:
    """One line on stderr for the failure ``exc`` (a bug: then its traceback); its exit status."""
    if isinstance(exc, KeyboardInterrupt):
        signum = exc.signum if isinstance(exc, interrupts.Interrupted) else None
        signum = signum or interrupts.interrupt_pending() or signal.SIGINT
        gate = _sig["said"]  # the one line, unless the watchdog said it (then wait for its exit)
        if gate is not None and not gate.acquire(blocking=False):
            gate.acquire()  # the watchdog has said it and is ending the process
        _say(prog, _interrupted_text(signum))
        return EXIT_INTERRUPTED
    if isinstance(exc, InputError):
        _say(prog, f"error: {exc}")
        return EXIT_BAD_INPUT
    if isinstance(exc, RunError):
        _say(prog, f"failed: {exc}")
    elif isinstance(exc, OSError):  # e.g. the disk filled up while writing
        where = f": {exc.filename}" if exc.filename else ""
        _say(prog, f"failed: {exc.strerror or exc}{where}")
    elif isinstance(exc, MemoryError):
        _say(prog, "failed: out of memory (use a smaller grid or fewer workers)")
    else:  # a bug: the error first, then the traceback to report it
        _say(prog, f"internal error: {type(exc).__name__}: {exc} (a bug; traceback follows)")
        traceback.print_exc()
    return EXIT_FAILED


_Body = Callable[[argparse.Namespace], int | None]


def script(build: Callable[[], argparse.ArgumentParser]) -> Callable[[_Body], Callable[..., int]]:
    """Decorator: ``body(args)`` becomes ``main(argv=None) -> int`` (:func:`guarded`)."""

    def wrap(body: _Body) -> Callable[..., int]:
        @functools.wraps(body)
        def main(argv: Sequence[str] | None = None) -> int:
            parser = build()
            return guarded(parser.prog, lambda: body(parser.parse_args(argv)))

        main.parser = build  # type: ignore[attr-defined]
        return main

    return wrap


def note_mujoco_warnings(run: outputs.RunDir) -> None:
    """Print one line if MuJoCo logged warnings during the run (they are in its folder)."""
    if run.mujoco_warnings:
        print(
            f"MuJoCo logged {run.mujoco_warnings} warning(s): {run.final / mujoco_log.MUJOCO_LOG}",
            file=sys.stderr,
        )


#: A safe point of a long run: Interrupted once an interruption was requested (even if swallowed).
checkpoint = interrupts.check_interrupt


def progress(fn: Callable[..., Any] = print) -> Callable[..., Any]:
    """``fn`` as a progress callback that is also a safe point (:data:`checkpoint`)."""

    def call(*args: Any, **kw: Any) -> Any:
        interrupts.check_interrupt()
        return fn(*args, **kw)

    return call


# --- signals ---------------------------------------------------------------------------------
#: Seconds the main thread has, after a signal, to start its clean-up before the watchdog does it
#: (the main thread may be inside a long C call, or waiting for worker threads).
GRACE_S = 3.0
#: Seconds the clean-up may take before the watchdog ends the process anyway.
CLEANUP_S = 60.0
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_REDELIVER = 255  # the byte by which the unraisable hook asks the watchdog to deliver again
_sig: dict[str, Any] = {
    "raised": False, "reraise": 0, "redeliver": 0, "prog": "cobot_drill", "wake": None,
    "said": None,  # while signals are handled: the gate of the interruption's one line
}  # fmt: skip


def _on_signal(signum: int, frame: Any) -> None:
    """The main thread's handler: record, raise Interrupted once (again if the first was
    swallowed, :func:`_unraisable`); inside a critical section, at its end."""
    interrupts.request_interrupt(signum)
    if interrupts.in_critical_section():
        interrupts.defer_interrupt()
        return
    if _sig["raised"] and not _sig["reraise"]:
        return  # a second signal while handling the first: the watchdog ends the process
    if _sig["reraise"]:
        _sig["reraise"] -= 1
    _sig["raised"] = True
    raise interrupts.Interrupted(signum)


def _unraisable(hook: Callable[[Any], None], u: Any) -> None:
    """``sys.unraisablehook``: an interruption in a ``__del__`` or C callback is delivered again."""
    if u.exc_type is not None and issubclass(u.exc_type, KeyboardInterrupt):
        _sig["reraise"] += 1
        with contextlib.suppress(Exception):  # the watchdog delivers it again, from outside
            _sig["wake"].send(bytes([_REDELIVER]))
        return
    hook(u)


def end_children(timeout_s: float = 1.0) -> None:
    """Terminate this process's worker processes, kill those still there after ``timeout_s``."""
    kids = multiprocessing.active_children()
    for p in kids:
        with contextlib.suppress(Exception):
            p.terminate()
    deadline = time.monotonic() + timeout_s
    for p in kids:
        with contextlib.suppress(Exception):
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()


def _emergency(signum: int) -> NoReturn:
    """The watchdog's way out: partial folders removed, workers ended, one line, exit 130."""
    for step in (_discard_all, end_children, lambda: sys.stdout.flush()):  # stdout may be None
        with contextlib.suppress(Exception):
            step()
    gate = _sig["said"]
    if gate is None or gate.acquire(blocking=False):
        msg = f"{_sig['prog']}: {_interrupted_text(signum)}\n"
        with contextlib.suppress(OSError):
            os.write(2, msg.encode())
    else:  # the main thread is saying it (its clean-up is over): let it finish the line
        time.sleep(0.5)
    os._exit(EXIT_INTERRUPTED)


def _watchdog(sock: socket.socket, finished: threading.Event) -> None:
    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(_SIGNALS))  # this thread takes the signals
    deadline: float | None = None
    first: int | None = None
    while not finished.is_set():
        timeout = None if deadline is None else max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select([sock], [], [], timeout)
        if ready:
            try:
                data = sock.recv(64)
            except OSError:
                return
            if not data:
                return
            for b in data:
                if b == _REDELIVER:  # swallowed in a __del__ or a C callback: deliver again
                    time.sleep(0.005)  # once the main thread is out of the hook
                    _sig["redeliver"] += 1
                    _thread.interrupt_main(first or signal.SIGINT)
                    continue
                if b not in _SIGNALS:
                    continue
                if _sig["redeliver"] > 0:  # our own re-delivery, not a new signal
                    _sig["redeliver"] -= 1
                    continue
                interrupts.request_interrupt(b)
                if first is None:
                    first = b
                    deadline = time.monotonic() + GRACE_S
                    end_children()  # a pool without workers lets the clean-up through at once
                elif not finished.is_set():
                    _emergency(first)  # asked twice: stop now
            continue
        if finished.is_set() or first is None:
            continue
        if interrupts.handling_interrupt.is_set():  # the main thread is cleaning up: let it
            interrupts.handling_interrupt.clear()
            deadline = time.monotonic() + CLEANUP_S
            continue
        _emergency(first)


@contextlib.contextmanager
def handle_signals(after: Callable[[int, Any], None] | None = None) -> Iterator[None]:
    """In the block SIGINT/SIGTERM raise Interrupted in the main thread; a watchdog cleans up and
    exits 130 if the main thread has not begun to within :data:`GRACE_S`, or on a second signal.
    ``after``: the handler left afterwards (default: the previous ones). Main thread only."""
    old = {s: signal.signal(s, _on_signal) for s in _SIGNALS}
    old_hook = sys.unraisablehook
    rsock, wsock = socket.socketpair()
    finished = threading.Event()
    dog = threading.Thread(target=_watchdog, args=(rsock, finished), daemon=True, name="sigdog")
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    old_fd = -1
    try:
        with interrupts.critical_section():  # a signal during the set-up is raised at its end
            sys.unraisablehook = functools.partial(_unraisable, old_hook)
            wsock.setblocking(False)
            old_fd = signal.set_wakeup_fd(wsock.fileno(), warn_on_full_buffer=False)
            _sig["wake"] = wsock
            _sig["said"] = threading.Lock()
            dog.start()  # unblocks both for itself
            signal.pthread_sigmask(signal.SIG_UNBLOCK, set(_SIGNALS))  # a pending one arrives
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        finished.set()
        signal.set_wakeup_fd(old_fd)
        for s, h in old.items():
            signal.signal(s, h if after is None else after)
        sys.unraisablehook = old_hook
        with contextlib.suppress(OSError):
            wsock.send(b"\0")  # wake the watchdog so it sees `finished`
        if dog.is_alive():
            dog.join(timeout=1.0)
        _sig["said"] = None
        rsock.close()
        wsock.close()


def _late_signal(signum: int, frame: Any) -> None:
    """After the body returned: results are final; leave at once without a traceback."""
    name = interrupts.signal_name(signum)
    _say(_sig["prog"], f"interrupted ({name}) while exiting; outputs kept")
    os._exit(EXIT_INTERRUPTED)


def run(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None) -> NoReturn:
    """A script's entry (``cli.run(main)``): MuJoCo's log printed, not in the working directory,
    signals handled (:func:`handle_signals`), exit with ``main``'s status; after an interruption
    within :data:`GRACE_S`, workers ended, even if worker threads are still inside a task."""
    build = getattr(main, "parser", None)
    _sig["prog"] = build().prog if callable(build) else Path(sys.argv[0]).name or "cobot_drill"
    mujoco_log.route_mujoco_log(None, console=True)
    try:
        with handle_signals(after=_late_signal):
            try:
                status = main(sys.argv[1:] if argv is None else list(argv))
            except SystemExit as exc:  # --help
                status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except KeyboardInterrupt as exc:  # arrived outside the body's own handling (e.g. pending
        _discard_all()  # since the start-up)
        _say(_sig["prog"], _interrupted_text(getattr(exc, "signum", signal.SIGINT)))
        status = EXIT_INTERRUPTED
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    if status == EXIT_INTERRUPTED:
        end_children()
        # The one line is out: the teardown's noise about the ended pools' closed wake-up pipes
        # ("Exception ignored ... Bad file descriptor") goes to the null device.
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), 2)
        # Exit normally (finalizers release the pools' semaphores), at the latest after GRACE_S.
        timer = threading.Timer(GRACE_S, os._exit, args=(EXIT_INTERRUPTED,))
        timer.daemon = True
        timer.start()
    sys.exit(status)
