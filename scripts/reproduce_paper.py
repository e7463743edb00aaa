"""Reproduce the paper with one command: every number and figure beside the paper's.

Runs the whole chain at paper settings (sine sweeps and fits, G, stability maps at k_eq 17000 and
401 N/m, parasitic and allowable maps, the 12 drilling trials) and writes DIR/report.md,
DIR/report.html (images inline) and DIR/report.json, with every stage's outputs in sub-folders
(DIR: a new folder under runs/ unless --out; it appears only once complete).
Beyond the paper it also runs the arm's physics (robot iiwa7_physical: T2, T4, T6 at theta_nom
without and with payloads beside the paper's, the tip stiffness, b_min's sensitivity to the
joints) and the robust region over the task's workspace.
--quick (coarse grids, one trial per set, fewer sweep points and task poses) is for CI.
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.provenance import lock_warning


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--out", type=cli.out_folder(), help="output folder (default: under runs/)")
    p.add_argument("--quick", action="store_true", help="coarse grids, one trial per set")
    p.add_argument("--seed", type=cli.seed(), default=0, help="random seed")
    return p


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    cfg = ReproduceConfig.make(a.quick, a.seed)
    with RunDir.create("reproduce_paper", a.out) as run:
        if (note := lock_warning()) is not None:
            print(note)
        rep = Reproduction(run.path, cfg, progress=cli.progress(print))
        t0 = time.perf_counter()
        md, page = rep.run()
        out = run.publish()
    cli.note_mujoco_warnings(run)
    n_fail = sum(r.passed is False for r in rep.rows)
    print(
        f"wrote {out / md.name} and {out / page.name} in {time.perf_counter() - t0:.0f} s; "
        f"{sum(r.passed is True for r in rep.rows)} checks pass, {n_fail} fail"
    )
    return 0


if __name__ == "__main__":
    cli.answer_early(main)

from cobot_drill.report import ReproduceConfig, Reproduction

if __name__ == "__main__":
    cli.run(main)
