"""Benchmark of the batched contact-stability episodes: episodes per second and the real-time
factor per core (simulated seconds per wall-clock second and core), for a batch of grid points
of the empirical map, and the projected time of the 40 x 40 x 4 map."""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.run import cli
from cobot_drill.run.backends import cores
from cobot_drill.run.quantities import DEFAULT_EPISODE_DURATION, EPISODE_DEFAULTS

# The simulator is imported at the end of this file, once the command line is checked.


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "--episodes", type=cli.integer(1, 10000), default=160, help="episodes in the batch"
    )
    p.add_argument("--threads", type=cli.workers(), default=0, help="rollout threads")
    p.add_argument(
        "--duration",
        type=DEFAULT_EPISODE_DURATION,
        default=EPISODE_DEFAULTS["duration_s"],
        help="episode length [s]",
    )
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    n_thr = args.threads or cores()
    settings = EpisodeSettings(duration_s=args.duration)
    corners = corners_from_bounds()
    rng = np.random.default_rng(0)
    specs = [
        corner_episode(corners[i % 4], 17000.0, float(m), float(b))
        for i, (m, b) in enumerate(
            zip(
                rng.uniform(1.5, 60, args.episodes),
                rng.uniform(40, 1600, args.episodes),
                strict=True,
            )
        )
    ]
    sim = BatchEpisodeSim(load_robot(), nthread=n_thr)
    t0 = time.perf_counter()
    sim.run(specs, settings)
    wall = time.perf_counter() - t0
    sim_s = args.episodes * (settings.duration_s + settings.settle_s)
    eps = args.episodes / wall
    print(
        f"{args.episodes} episodes of {settings.duration_s:g} s on {n_thr} thread(s): {wall:.1f} s"
    )
    print(f"episodes per second: {eps:.2f}")
    print(f"real-time factor: {sim_s / wall:.1f} total, {sim_s / wall / n_thr:.1f} per core")
    print(f"projected 40 x 40 x 4 = 6400 episodes: {6400 / eps / 60:.1f} min")
    return 0


if __name__ == "__main__":
    cli.answer_early(main)

import numpy as np

from cobot_drill import load_robot
from cobot_drill.analysis import corners_from_bounds
from cobot_drill.experiments.episodes import BatchEpisodeSim, EpisodeSettings
from cobot_drill.validation.boundary import corner_episode

if __name__ == "__main__":
    cli.run(main)
