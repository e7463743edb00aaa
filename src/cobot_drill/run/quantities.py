"""One allowed range per user-given quantity, in the same words for the command line
(``conv("35")``), code (``.check(m, "m")``) and config fields (``param(..., **X.meta)``)."""

from __future__ import annotations

import argparse
import dataclasses
import numbers
from typing import Any

from cobot_drill.config import as_float, range_text, within
from cobot_drill.errors import InputError

#: Seeds are integers in [0, SEED_MAX] (the conventional 32-bit seeds; numpy takes any >= 0).
SEED_MAX = 2**32 - 1


class _Range:
    """``conv(text)``: ArgumentTypeError; ``check(value, name)``: InputError naming ``name``."""

    def __call__(self, text: str) -> Any:
        try:
            value = self._parse(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {self._kind} (allowed: {self.bounds})"
            ) from None
        if not self.within(value):
            shown = value if isinstance(value, int) else str(text).strip()  # an int as parsed
            raise argparse.ArgumentTypeError(
                f"{shown} is outside the allowed range{self._sep} {self.bounds}"
            )
        return value

    def check(self, value: Any, name: str) -> Any:
        if isinstance(value, bool) or not isinstance(value, self._type):
            raise InputError(f"{name} must be {self._must}{self.bounds}, got {value!r}")
        if not self.within(self._cast(value)):
            raise InputError(
                f"{name} = {value!r} is outside the allowed range{self._sep} {self.bounds}"
            )
        return self._cast(value)


@dataclasses.dataclass(frozen=True)
class Real(_Range):
    """A finite float within ``[lo, hi]`` (``lo_open``/``hi_open`` exclude an end) [unit]."""

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False
    hi_open: bool = False
    _kind, _must, _sep = "a number", "a number in ", ""
    _type, _parse, _cast = numbers.Real, float, staticmethod(as_float)

    @property
    def bounds(self) -> str:
        return range_text(self.meta)

    @property
    def meta(self) -> dict[str, Any]:  # the range as keywords of config.param
        return dataclasses.asdict(self)

    def within(self, value: float) -> bool:
        return within(value, self.meta)


@dataclasses.dataclass(frozen=True)
class Integer(_Range):
    """An integer within ``[lo, hi]``, or 0 meaning ``zero`` if given (``"off"``)."""

    lo: int
    hi: int
    unit: str = ""
    zero: str | None = None
    _kind, _must, _sep, _type, _cast = "an integer", "", ":", numbers.Integral, int

    @staticmethod
    def _parse(text: str) -> int:
        return int(str(text).strip(), 10)

    @property
    def bounds(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        text = f"an integer in [{self.lo}, {self.hi}]{unit}"
        return f"0 ({self.zero}) or {text}" if self.zero is not None and self.lo > 0 else text

    @property
    def meta(self) -> dict[str, Any]:  # the range as keywords of config.param
        if self.zero is not None:
            raise ValueError("a configuration field cannot say what 0 means")  # a programming error
        return {"lo": self.lo, "hi": self.hi, "unit": self.unit}

    def within(self, value: int) -> bool:
        return (value == 0 and self.zero is not None) or self.lo <= value <= self.hi


# --- the quantities ----------------------------------------------------------------------------
#: Admittance mass m of Y = 1/(m s + b) [kg]: the paper's maps span (0, 60]; outside this range
#: the loop's numbers lose meaning (and precision).
ADMITTANCE_MASS = Real(0.01, 1000.0, "kg")
#: Admittance damping b [N*s/m]: the paper's maps span (0, 1600].
ADMITTANCE_DAMPING = Real(0.1, 1e5, "N*s/m")
#: Equivalent stiffness k_eq = k_h + k_e [N/m]: the paper's 401 .. 17000; up to a steel plate's.
STIFFNESS = Real(1.0, 1e7, "N/m")
#: Equivalent (human-arm) mass m_eq [kg] and damping b_eq [N*s/m] of a corner.
CORNER_MASS = Real(0.0, 50.0, "kg")
CORNER_DAMPING = Real(0.0, 1000.0, "N*s/m")
#: The board's tangential stiffness beyond the hand's [N/m] (cartesian_map.py; 0: sliding).
TANGENTIAL_STIFFNESS = Real(0.0, 1e7, "N/m")
#: The board's tilt about base z [deg], the tool turned with it (the iiwa reaches across it).
BOARD_TILT = Real(-30.0, 30.0, "deg")
#: Masses of the Cartesian map (cartesian_map.py --n-m: m_max·k/n_m, k = 1 .. n_m).
CARTESIAN_MASSES = Integer(2, 60)
#: A random seed.
SEED = Integer(0, SEED_MAX)
#: Trials of one set (run_drill.py --reps, the API's reps).
REPS = Integer(1, 100)
#: Trials run together through one batched loop (the API's batch, compare_sets.py --batch).
BATCH = Integer(1, 256)
#: Grid points per axis of an analytic (m, b) map (500: ~2 GB of frequency responses).
MAP_POINTS = Integer(2, 500)
#: Grid points per axis of a simulated (m, b) map (one MuJoCo episode per point and corner).
EPISODE_MAP_POINTS = Integer(2, 100)
#: The paper's (m, b) map: (0, 60] kg x (0, 1600] N*s/m, 200 x 200 points (MapGrid's defaults).
PAPER_GRID = {"m_max": 60.0, "b_max": 1600.0, "n_m": 200, "n_b": 200}

#: The joint position controller's rate [Hz] (the arm's 1 kHz FRI clock).
JPC_RATE_HZ = 1000
#: Sine-sweep frequencies [Hz] (SweepConfig's fmin, fmax): the open band below the JPC's Nyquist.
SWEEP_FREQUENCY = Real(0.0, JPC_RATE_HZ / 2.0, "Hz", lo_open=True, hi_open=True)
#: Frequencies below this are measured in one multisine run [Hz] (0: never).
MULTISINE_BELOW = Real(0.0, JPC_RATE_HZ / 2.0, "Hz", hi_open=True)
#: A sweep's excitation amplitude (peak deviation of a joint's reference) [deg].
SWEEP_AMPLITUDE = Real(0.0, 90.0, "deg", lo_open=True)
#: Log-spaced frequencies of a sweep.
SWEEP_FREQUENCIES = Integer(4, 400)
#: Measured periods per sweep run (>= 2: the per-period spread is the uncertainty).
SWEEP_PERIODS = Integer(2, 50)

#: The arm's joints (a light copy of ``constants.N_ARM``; a test checks that they agree).
N_ARM = 7


def check_sweep_joints(joints: tuple, n_arm: int = N_ARM) -> None:
    """A sweep's joints: ints in 1..``n_arm``, at least one, none repeated; else InputError."""
    bad = [j for j in joints if not (isinstance(j, int) and 1 <= j <= n_arm)]
    if bad or not joints:
        raise InputError(f"unknown joint(s) {bad or '(none given)'}; valid joints: 1..{n_arm}")
    if len(set(joints)) != len(joints):
        raise InputError(f"joints {list(joints)} repeat a joint")


def check_sweep_band(fmin: float, fmax: float, options: bool = False) -> None:
    """A sweep's band: fmin below fmax [Hz]; else InputError naming the fields (``SweepConfig``'s
    check, light) or with ``options`` the command line's ``--fmin``/``--fmax``."""
    if not fmin < fmax:
        if options:
            raise InputError(f"--fmin {fmin:g} Hz must be below --fmax {fmax:g} Hz")
        raise InputError(f"fmin = {fmin} Hz must be below fmax = {fmax} Hz")


def parse_pose(text: str | None, n_arm: int = N_ARM) -> tuple[float, ...] | None:
    """``--pose``: ``n_arm`` comma-separated joint angles [rad], None for 'nom'; else InputError."""
    if text is None or text == "nom":
        return None
    try:
        q = tuple(float(x) for x in text.split(","))
    except ValueError:
        q = ()
    if len(q) != n_arm:
        raise InputError(
            f"--pose {text!r}: give {n_arm} comma-separated joint angles [rad] or 'nom'"
        )
    return q


#: The default sweep (``SweepConfig()``'s, tested) for the command line's help.
SWEEP_DEFAULTS = {
    "amplitude_deg": 0.5, "fmin": 0.01, "fmax": 20.0, "nfreq": 25, "periods": 3,
    "multisine_below_hz": 1.0, "workers": 0,
}  # fmt: skip
#: A contact-stability episode's length after taring [s] (EpisodeSettings.duration_s).
EPISODE_DURATION = Real(0.5, 120.0, "s")
#: The least time to fit an episode's mode after its pulse [s]: 3 periods at 2 Hz.
MIN_FIT_S = 1.5
#: The default episode (``EpisodeSettings()``'s, tested) for the command line [s, N].
EPISODE_DEFAULTS = {
    "duration_s": 12.0, "preload_N": 20.0, "pulse_at_s": 4.0, "fit_delay_s": 0.5,
    "min_duration_s": 6.02,
}  # fmt: skip
#: The default episode's length [s]: at least its shortest (the fit after the pulse).
DEFAULT_EPISODE_DURATION = dataclasses.replace(
    EPISODE_DURATION, lo=EPISODE_DEFAULTS["min_duration_s"]
)
#: The feed force on the handle towards the board [N] (EpisodeSettings.preload_N).
FEED_FORCE = Real(0.0, 200.0, "N")
#: Extra latency of every joint reference, whole 1 ms ticks [ms] (CommandFaults.latency_ms).
COMMAND_LATENCY = Integer(0, 200, "ms")
#: The empirical map's default masses [kg] (validation's DEFAULT_MASSES, tested).
EMPIRICAL_MASSES = {"m_min": 1.0, "m_max": 60.0, "n_m": 20}
#: Gain margins are capped at +-MARGIN_CAP_DB [dB] (a factor of 100): "at least that much".
MARGIN_CAP_DB = 40.0
#: A required worst-case gain margin [dB] (the design's, a driving mode's): below the cap.
REQUIRED_MARGIN = Real(0.0, MARGIN_CAP_DB, "dB", hi_open=True)
#: A side of the Rerun viewer's window [px] (snapshot.py --window).
WINDOW_SIDE = Integer(100, 8000, "px")
#: The viewer's default window (the issue's reference size) [px].
SNAPSHOT_WINDOW = (1600, 1000)
