"""Screenshots of a Rerun recording in the real viewer, headless, at chosen moments.

    python scripts/snapshot.py runs/<run>/trial_00.rrd --at 2.0 6.0 12.0 --out /tmp/shots

Opens the recording in the Rerun viewer (``rerun --headless``: no display needed; without a GPU
it renders with Mesa's software Vulkan, Debian package mesa-vulkan-drivers) with its stored layout,
moves the time cursor to each moment of sim_time [s] and writes what a user would see as
t<seconds>s.png (one per moment, window size pixels) into a new folder --out, with viewer.log.
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 the viewer failed,
130 interrupted (Ctrl-C: the viewer ended, no folder left).
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
from pathlib import Path

from cobot_drill.run import cli
from cobot_drill.run.quantities import SNAPSHOT_WINDOW, WINDOW_SIDE


def _window(text: str) -> tuple[int, int]:
    """``--window WxH`` [px], each side within :data:`WINDOW_SIDE`."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected WIDTHxHEIGHT, e.g. 1600x1000"
        ) from None
    if not (WINDOW_SIDE.within(w) and WINDOW_SIDE.within(h)):
        raise argparse.ArgumentTypeError(
            f"window {w}x{h} px outside {WINDOW_SIDE.lo}..{WINDOW_SIDE.hi} px"
        )
    return w, h


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("rrd", help="the recording (.rrd), e.g. runs/<run>/trial_00.rrd")
    p.add_argument("--at", type=float, nargs="+", required=True, metavar="SECONDS",
                   help="moments on the recording's sim_time [s]")  # fmt: skip
    p.add_argument("--out", required=True, help="output folder (must not exist)")
    p.add_argument("--window", type=_window, default=SNAPSHOT_WINDOW, metavar="WxH",
                   help=f"viewer window [px] (default: {SNAPSHOT_WINDOW[0]}x"
                        f"{SNAPSHOT_WINDOW[1]})")  # fmt: skip
    return p


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    # InputError: 2; SnapshotError: 1; Ctrl-C: the viewer is ended, the partial folder removed
    for path in render_snapshots(a.rrd, a.at, a.out, window=a.window):
        print(path)
    return 0


def check_paths(a: argparse.Namespace) -> None:
    """``--out`` new and the recording a file (as :func:`render_snapshots`), without Rerun."""
    cli.check_new_folder(a.out)
    cli.check_recording_file(Path(a.rrd).resolve())


if __name__ == "__main__":
    cli.answer_early(main, check_paths)

from cobot_drill.recording.snapshot import render_snapshots

if __name__ == "__main__":
    cli.run(main)
