"""Screenshots of a Rerun recording in the real viewer, headless, at chosen moments.

    python scripts/snapshot.py runs/<run>/trial_00.rrd --at 2.0 6.0 12.0 --out /tmp/shots

Opens the recording in the Rerun viewer (``rerun --headless``: no display needed; without a GPU
it renders with Mesa's software Vulkan, Debian package mesa-vulkan-drivers) with its stored layout,
moves the time cursor to each moment of sim_time [s] and writes what a user would see as
t<seconds>s.png (one per moment, window size pixels) into a new folder --out, with viewer.log.
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 the viewer failed,
130 interrupted (Ctrl-C: the viewer ended, no folder left).
"""

from __future__ import annotations

import argparse
import signal
import sys

if __name__ == "__main__":  # Ctrl-C and SIGTERM end the start-up too (see the except below)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)

try:
    from cobot_drill.errors import InputError
    from cobot_drill.recording.snapshot import WINDOW, SnapshotError, render_snapshots
except KeyboardInterrupt:  # Ctrl-C while importing (rerun, MuJoCo): one line, 130
    print("snapshot.py: interrupted while starting; nothing written", file=sys.stderr)
    sys.exit(130)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(f"snapshot.py: error: {message}", file=sys.stderr)
        sys.exit(2)


def _window(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected WIDTHxHEIGHT, e.g. 1600x1000"
        ) from None
    return w, h


def main(argv: list[str] | None = None) -> int:
    p = _Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("rrd", help="the recording (.rrd), e.g. runs/<run>/trial_00.rrd")
    p.add_argument("--at", type=float, nargs="+", required=True, metavar="SECONDS",
                   help="moments on the recording's sim_time [s]")  # fmt: skip
    p.add_argument("--out", required=True, help="output folder (must not exist)")
    p.add_argument("--window", type=_window, default=WINDOW, metavar="WxH",
                   help=f"viewer window [px] (default: {WINDOW[0]}x{WINDOW[1]})")  # fmt: skip
    a = p.parse_args(argv)
    try:
        paths = render_snapshots(a.rrd, a.at, a.out, window=a.window)
    except InputError as exc:
        print(f"snapshot.py: error: {exc}", file=sys.stderr)
        return 2
    except SnapshotError as exc:
        print(f"snapshot.py: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: the viewer is ended and the partial folder removed
        print("snapshot.py: interrupted; nothing written", file=sys.stderr)
        return 130
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
