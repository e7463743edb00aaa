"""Benchmark: how fast the command line answers, against starting Python, in the same run.

Times (wall, the best of --repeats) ``python -c pass`` (the baseline), ``run_drill.py --help``,
``run_drill.py --seed -1`` (rejected: exit 2) and, for scale, importing what run_drill.py needs
for its work; prints each and its ratio to the baseline. Goal (issue 25): --help and a rejection
within 1 s on a quiet 2-core machine.
"""

from __future__ import annotations

import signal

if __name__ == "__main__":  # a Ctrl-C or SIGTERM while importing waits for cli.run: one line, 130
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})

import argparse
import subprocess
import sys
import time
from pathlib import Path

from cobot_drill.errors import RunError
from cobot_drill.run import cli

SCRIPTS = Path(__file__).resolve().parent
#: (label, command after the interpreter, expected exit status).
CASES = [
    ("python -c pass (baseline)", ["-c", "pass"], 0),
    ("run_drill.py --help", [str(SCRIPTS / "run_drill.py"), "--help"], 0),
    ("run_drill.py --seed -1", [str(SCRIPTS / "run_drill.py"), "--seed", "-1"], 2),
    (
        "the imports of run_drill.py's work",
        ["-c", "import cobot_drill.experiments.session, cobot_drill.report.maps"],
        0,
    ),
]


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--repeats", type=cli.integer(1, 50), default=5, help="runs of each command")
    return p


def _wall_s(argv: list[str], status: int) -> float:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, *argv], capture_output=True)
    wall = time.perf_counter() - t0
    if p.returncode != status:
        raise RunError(f"{' '.join(argv)} exited {p.returncode}, expected {status}")
    return wall


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    best = {}
    for _ in range(a.repeats):  # interleaved, so that a load change affects every case alike
        for label, argv, status in CASES:
            cli.checkpoint()
            best[label] = min(best.get(label, float("inf")), _wall_s(argv, status))
    base = best[CASES[0][0]]
    for label, _, _ in CASES:
        print(f"{label:<36} {best[label]:6.3f} s  {best[label] / base:6.1f} x baseline")
    return 0


if __name__ == "__main__":
    cli.run(main)
