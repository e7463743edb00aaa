"""Benchmark: how fast the command line answers, against starting Python, in the same run.

Times (wall, the best of --repeats) ``python -c pass`` (the baseline), then for every script of
scripts/ its ``--help`` (exit 0) and a bad input (exit 2: ``run_drill.py --seed -1``, else an
unknown option), and, for scale, importing what run_drill.py needs for its work; prints each, its
ratio to the baseline and the worst of the scripts. Goal (issue 25): --help and a rejection
within 1 s on a quiet 2-core machine.
"""

# ruff: noqa: E402 (the heavy imports come after the signals are held)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cobot_drill.errors import RunError
from cobot_drill.run import cli

SCRIPTS = Path(__file__).resolve().parent
#: A bad input per script (exit status 2), where an unknown option is not the one to time.
BAD_INPUT = {
    "run_drill.py": ["--seed", "-1"],  # issue 25's case
    "snapshot.py": ["x.rrd", "--at", "1", "--out", "shots", "--window", "50x50"],
}
BASELINE = ("python -c pass (baseline)", ["-c", "pass"], 0)
WORK = (
    "the imports of run_drill.py's work",
    ["-c", "import cobot_drill.experiments.session, cobot_drill.report.maps"],
    0,
)


def cases() -> list[tuple[str, list[str], int]]:
    """(label, command after the interpreter, expected exit status): the baseline, every
    script's --help and bad input, the work's imports."""
    out = [BASELINE]
    for path in sorted(SCRIPTS.glob("*.py")):
        bad = BAD_INPUT.get(path.name, ["--no-such-option"])
        out.append((f"{path.name} --help", [str(path), "--help"], 0))
        out.append((f"{path.name} {' '.join(bad)}", [str(path), *bad], 2))
    return [*out, WORK]


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--repeats", type=cli.integer(1, 50), default=5, help="runs of each command")
    return p


def _wall_s(argv: list[str], status: int, cwd: str) -> float:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, *argv], capture_output=True, cwd=cwd)
    wall = time.perf_counter() - t0
    if p.returncode != status:
        raise RunError(f"{' '.join(argv)} exited {p.returncode}, expected {status}")
    return wall


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    todo = cases()
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cwd:  # nothing is written; if it were, not here
        for _ in range(a.repeats):  # interleaved, so that a load change affects every case alike
            for label, argv, status in todo:
                cli.checkpoint()
                best[label] = min(best.get(label, float("inf")), _wall_s(argv, status, cwd))
    base = best[BASELINE[0]]
    width = max(len(label) for label, _, _ in todo)
    for label, _, _ in todo:
        print(f"{label:<{width}} {best[label]:6.3f} s  {best[label] / base:6.1f} x baseline")
    for kind, status in (("--help", 0), ("bad input", 2)):
        label = max((c[0] for c in todo[1:-1] if c[2] == status), key=best.__getitem__)
        print(f"worst {kind}: {label} {best[label]:.3f} s (best of {a.repeats}; goal <= 1 s)")
    return 0


if __name__ == "__main__":
    cli.answer_early(main)
    cli.run(main)
