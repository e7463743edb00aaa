"""The scripts' command line: :class:`Parser`, the converters of :mod:`.converters` and the exits
of :mod:`.exits` under one name; light to import (a script's shape: docs/index.md)."""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.errors import InputError
from cobot_drill.run import converters as conv
from cobot_drill.run.backends import BACKENDS, Backend, make_backend, physics_threads
from cobot_drill.run.converters import *  # noqa: F403 (the converters, as cli.NAME)
from cobot_drill.run.converters import __all__ as _converters
from cobot_drill.run.exits import (
    CLEANUP_S,
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    GRACE_S,
    checkpoint,
    end_children,
    guarded,
    handle_signals,
    note_mujoco_warnings,
    progress,
    run,
    script,
)
from cobot_drill.run.quantities import ADMITTANCE_DAMPING, ADMITTANCE_MASS, MAP_POINTS, PAPER_GRID

__all__ = [
    *_converters,
    "CLEANUP_S", "EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OK", "GRACE_S",
    "Parser", "UsageError", "about", "add_controller_argument", "add_map_arguments",
    "add_pair_argument", "add_runner_arguments", "answer_early", "backend_of",
    "checkpoint", "end_children", "guarded", "handle_signals", "note_mujoco_warnings",
    "progress", "run", "script",
]  # fmt: skip


class UsageError(InputError):
    """A command-line option is missing, unknown or has an invalid value."""


def add_runner_arguments(
    p: argparse.ArgumentParser, default: str = "local", workers_help: str = "threads/processes"
) -> None:
    """``--backend``, ``--workers``, ``--ray-address`` (:func:`backend_of` builds the backend)."""
    p.add_argument(
        "--backend", type=conv.text("a backend", BACKENDS), default=default,
        help="where the tasks run: local threads, worker processes or Ray (the 'cluster' extra)",
    )  # fmt: skip
    p.add_argument(
        "--workers", type=conv.workers(), default=0, help=f"{workers_help} (0: all cores)"
    )
    p.add_argument(
        "--ray-address", type=conv.text("a Ray address"), default=None,
        help="with --backend ray: the cluster to join ('auto' on a node after `ray start "
             "--head`, or ray://HOST:10001); default: a local Ray instance of --workers CPUs",
    )  # fmt: skip


def add_map_arguments(ap: argparse.ArgumentParser) -> None:
    """The options every map script shares (the (m, b) grid's defaults: the paper's)."""
    g = PAPER_GRID
    add_robot_argument(ap, "arm of scenarios/robots/", listed=False)
    ap.add_argument(
        "--plant", type=conv.PlantSpec(), default=None,
        help="'paper', 'model', 'sim' (the robot as simulated: G at the tool point, tool mass, "
             "multibody arm, contact, the sampled loop) or an identification.json path "
             "(default: the robot's)",
    )  # fmt: skip
    ap.add_argument("--m-max", type=ADMITTANCE_MASS, default=g["m_max"], help="largest m [kg]")
    ap.add_argument(
        "--b-max", type=ADMITTANCE_DAMPING, default=g["b_max"], help="largest b [N*s/m]"
    )
    ap.add_argument("--n-m", type=MAP_POINTS, default=g["n_m"], help="number of m values")
    ap.add_argument("--n-b", type=MAP_POINTS, default=g["n_b"], help="number of b values")
    ap.add_argument("--m-min", type=ADMITTANCE_MASS, help="smallest m [kg] (default m_max/n_m)")
    ap.add_argument("--b-min", type=ADMITTANCE_DAMPING, help="smallest b (default b_max/n_b)")
    ap.add_argument(
        "--config", type=conv.scenario("analysis settings file"), default=None,
        help="analysis settings: bounds, cost ([bounds], [cost], [sampled]); a name of "
             "scenarios/ or your own file, with or without .toml (default analysis)",
    )  # fmt: skip
    add_controller_argument(ap)
    add_pair_argument(ap)
    ap.add_argument(
        "--out", type=conv.out_folder(), help="output folder (new; default under runs/)"
    )


def add_controller_argument(ap: argparse.ArgumentParser) -> None:
    """``--controller``: the controller specification file (rate, H, Y's method)."""
    ap.add_argument(
        "--controller", type=conv.scenario("controller specification"), default=None,
        help="controller specification (rate, force filter H, discretisation of Y): a name of "
             "scenarios/ or your own file, with or without .toml (default controller)",
    )  # fmt: skip


def add_robot_argument(
    ap: argparse.ArgumentParser, help: str, default: str = DEFAULT_ROBOT, listed: bool = True
) -> None:
    """``--robot NAME`` (``listed``: argparse refuses other names; else the early check does)."""
    names = conv.robot_names() if listed else None
    ap.add_argument("--robot", type=conv.text("a robot name", names), default=default, help=help)


def add_pair_argument(ap: argparse.ArgumentParser, what: str = "mark and report") -> None:
    """``--pair M,B``: an own admittance pair, repeatable (:data:`PAIR`)."""
    ap.add_argument(
        "--pair", type=conv.PAIR, action="append", default=None,
        help=f"an own admittance pair M,B [kg, N*s/m] to {what}, repeatable",
    )  # fmt: skip


def backend_of(args: argparse.Namespace) -> Backend:
    """The backend of :func:`add_runner_arguments`' options (UsageError: ``--ray-address`` without
    ``--backend ray``)."""
    if args.ray_address is not None and args.backend != "ray":
        raise UsageError("--ray-address needs --backend ray")
    return make_backend(args.backend, args.workers, args.ray_address)


# --- parser ----------------------------------------------------------------------------------
class Parser(argparse.ArgumentParser):
    """``argparse`` with one-line errors (UsageError, exit 2), help stating bounds and defaults."""

    def __init__(self, script_file: str | Path, description: str | None = None, **kw: Any):
        kw.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(prog=Path(script_file).name, description=description, **kw)

    def add_argument(self, *args: Any, **kw: Any) -> argparse.Action:
        help_text = kw.get("help")
        if help_text is not None and help_text != argparse.SUPPRESS:
            bounds = getattr(kw.get("type"), "bounds", None)
            if bounds and "allowed" not in help_text:
                help_text += f"; allowed: {bounds.replace('%', '%%')}"
            default = kw.get("default")
            shows_default = "%(default)" in help_text or "default" in help_text
            if default not in (None, False, argparse.SUPPRESS) and not shows_default:
                help_text += " (default: %(default)s)"
            kw["help"] = help_text
        return super().add_argument(*args, **kw)

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see {self.prog} --help)")


@contextlib.contextmanager
def about(source: str | Path) -> Iterator[None]:
    """Input errors raised in the block name ``source`` (a file) if they do not already."""
    try:
        yield
    except InputError as exc:
        if str(source) in str(exc):
            raise
        raise type(exc)(f"{source}: {exc}") from None


def answer_early(
    main: Callable[..., int], check: Callable[[argparse.Namespace], Any] | None = None
) -> None:
    """Before the heavy imports: ``--help``, or options that the parser, the physics threads'
    variable or ``check(args)`` (light loaders of the input files) refuse, end the process with
    ``main``'s status and line."""
    parser = main.parser()  # type: ignore[attr-defined]

    def body() -> None:
        with warnings.catch_warnings():  # main says them, once
            warnings.simplefilter("ignore")
            args = parser.parse_args(sys.argv[1:])  # --help: prints, exits 0
            physics_threads()  # its environment variable, read once a batch is built
            if check is not None:
                check(args)

    status = guarded(parser.prog, body)
    if status != EXIT_OK:
        sys.exit(status)
