"""Failure paths of model loading, names and configuration files."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from cobot_drill import ConfigError, KinematicsError, ModelError, load_mujoco
from cobot_drill import constants as C
from cobot_drill.analysis.plant import check_servo
from cobot_drill.config import from_table, load_toml, param, require_tables
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import InputError, RunError
from cobot_drill.model.robot import load_pinocchio, load_robot_files
from cobot_drill.run import cli, interrupts


def test_missing_mjcf(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(ModelError, match=r"nope\.xml: MJCF file not found"):
        load_mujoco(missing)
    with pytest.raises(ModelError, match=r"nope\.xml"):
        load_robot_files(scene=missing)


@pytest.mark.parametrize(
    ("text", "mujoco_says"),
    [
        ("<mujoco><worldbody><body></mujoco>", "XML parse error"),
        ('<mujoco><worldbody><geom type="blob"/></worldbody></mujoco>', "invalid keyword"),
    ],
)
def test_malformed_mjcf_names_file_and_mujoco_message(tmp_path, text, mujoco_says):
    bad = tmp_path / "bad.xml"
    bad.write_text(text)
    with pytest.raises(ModelError, match=rf"bad\.xml: MuJoCo could not .*{mujoco_says}"):
        load_mujoco(bad)
    with pytest.raises(ModelError, match=r"bad\.xml"):
        load_pinocchio(bad)


def test_unknown_site_lists_valid_ones(kin):
    with pytest.raises(ModelError, match=r"unknown site 'tip'; valid sites: .*tcp"):
        kin.fk(C.THETA_NOM, "tip")


def test_unknown_joint_lists_valid_ones(robot):
    import mujoco

    from cobot_drill.model.robot import name_id

    with pytest.raises(ModelError, match=r"unknown joint 'j8'; valid joints: j1, j2"):
        name_id(robot.mj_model, mujoco.mjtObj.mjOBJ_JOINT, "j8", "joint")


@pytest.mark.parametrize(
    ("q", "match"),
    [
        ([0, 0, 0], "7 joint angles"),
        ([0, 0, 0, 0, 0, 0, float("nan")], "non-finite"),
        ([0, 2.2, 0, 0, 0, 0, 0], r"joint j2 = 2\.2.* \[-2\.09440, 2\.09440\] rad"),
        ([0, 0, 0, 0, 0, 0, -3.1], r"joint j7 .*-3\.05433"),
    ],
)
def test_configuration_rejected(robot, q, match):
    with pytest.raises(KinematicsError, match=match):
        robot.check_configuration(q)


@dataclasses.dataclass(frozen=True)
class _Human:
    m_h: float = param(2.0, lo=0.0, hi=5.0, unit="kg")
    delay_s: float = param(0.18, lo=0.0, hi=1.0, lo_open=True, unit="s")
    name: str = param("expert", choices=("expert", "novice"))
    reps: int = param(4, lo=1, hi=100)
    gains: tuple[float, ...] = param([1.0, 2.0], lo=0.0)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"m_hh": 1.0}, r"h\.toml: \[human\]: unknown key 'm_hh'; valid keys: delay_s, gains"),
        ({"m_h": "heavy"}, r"\[human\]\.m_h must be a number \[0, 5\] kg, got 'heavy'"),
        ({"m_h": True}, r"m_h must be a number"),
        ({"m_h": 7.5}, r"\[human\]\.m_h = 7\.5 is outside the allowed range \[0, 5\] kg"),
        ({"m_h": float("nan")}, r"m_h = nan is outside"),
        ({"delay_s": 0.0}, r"delay_s = 0\.0 is outside the allowed range \(0, 1\] s"),
        ({"name": "robot"}, r"name = 'robot' is not one of 'expert', 'novice'"),
        ({"reps": 2.5}, r"reps must be an integer"),
        ({"gains": [1.0, -1.0]}, r"gains\[1\] = -1\.0 is outside"),
        ({"gains": 3.0}, r"gains must be an array"),
        # TOML integers are unbounded in tomllib: 10**400 is outside the range, not an OverflowError
        ({"m_h": 10**400}, r"\[human\]\.m_h = inf is outside the allowed range \[0, 5\] kg"),
        ({"reps": -(10**400)}, r"reps = -inf is outside the allowed range \[1, 100\]"),
        ({"gains": [10**400]}, r"gains\[0\] = inf is outside the allowed range \[0, inf\)$"),
    ],
)
def test_config_validation_names_file_key_and_range(table, match):
    with pytest.raises(ConfigError, match=match):
        from_table(_Human, table, source="h.toml", section="human")


def test_config_accepts_valid_table():
    h = from_table(_Human, {"m_h": 5, "gains": [0.5]}, source="h.toml", section="human")
    assert h == _Human(m_h=5.0, gains=(0.5,))
    assert isinstance(h.m_h, float)


def test_load_toml_errors(tmp_path):
    with pytest.raises(ConfigError, match="scenario file not found"):
        load_toml(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("a = [1,\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        load_toml(bad)
    with pytest.raises(ConfigError, match=r"x\.toml: unknown table 'humna'; valid tables: human"):
        require_tables({"humna": {}}, source="x.toml", allowed=("human",))


def test_bare_scenario_names_ignore_the_working_directory(tmp_path, monkeypatch):
    """A stray human.toml in the working directory must not replace scenarios/human.toml."""
    from cobot_drill.world.human import load_human

    default = load_human()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "human.toml").write_text("[human]\nm_h = 4.5\n")
    assert load_human() == default
    assert load_human("human.toml").m_h == 4.5  # an explicit path is taken as given
    with pytest.raises(ConfigError, match=r"/scenarios/nope\.toml: scenario file not found"):
        load_toml("nope")


def _configs():
    from cobot_drill.experiments.episodes import EpisodeSettings
    from cobot_drill.experiments.trial import TrialConfig
    from cobot_drill.world.faults import CommandFaults
    from cobot_drill.world.human import HumanParams, ReleaseParams
    from cobot_drill.world.workpiece import Material

    return [
        (lambda: HumanParams(m_h=100.0), r"HumanParams\.m_h = 100\.0 is outside the allowed range"),
        (lambda: HumanParams(b_h=-5.0), r"HumanParams\.b_h = -5\.0"),
        (lambda: dataclasses.replace(HumanParams(), k_h=2e4), r"HumanParams\.k_h = 20000\.0"),
        (lambda: TrialConfig(settle_s=100.0), r"TrialConfig\.settle_s = 100\.0"),
        (
            lambda: ControllerSpec(admittance_rate_hz=5.0),
            r"ControllerSpec\.admittance_rate_hz = 5\.0",
        ),
        (lambda: CommandFaults(latency_ms=-3), r"CommandFaults\.latency_ms = -3\.0"),
        (lambda: EpisodeSettings(preload_N=-50.0), r"EpisodeSettings\.preload_N = -50\.0"),
        (lambda: Material("board", k_e=50.0), r"Material\.k_e = 50\.0 is outside"),
        (lambda: Material(" "), r"a material needs a name"),
        (lambda: ReleaseParams(mode="later"), r"ReleaseParams\.mode = 'later' is not one of"),
    ]


@pytest.mark.parametrize(("build", "match"), _configs())
def test_configs_built_in_code_are_validated_too(build, match):
    """Ranges hold for objects built directly or with dataclasses.replace, not only from TOML."""
    with pytest.raises(ConfigError, match=match):
        build()


# --- the command-line layer (cobot_drill.run.cli) ---------------------------------------------
def _parser():
    p = cli.Parser("prog.py", "doc")
    p.add_argument("--m", type=cli.real(0.01, 1000.0, "kg"), default=20.0, help="mass [kg]")
    p.add_argument("--n", type=cli.count_or_off(2, 200), default=40, help="points")
    p.add_argument("--seed", type=cli.seed(), default=0, help="seed")
    p.add_argument(
        "--pair", type=cli.vector(("m", cli.ADMITTANCE_MASS), ("b", cli.ADMITTANCE_DAMPING))
    )
    return p


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--m", "1e300"], r"^argument --m: 1e300 is outside the allowed range \[0.01, 1000\] kg"),
        (["--m", "nan"], "argument --m: nan is outside"),
        (["--m", "x"], r"argument --m: 'x' is not a number \(allowed: \[0.01, 1000\] kg\)"),
        (["--n", "1"], r"argument --n: 1 is outside the allowed range: 0 \(off\) or an integer"),
        (["--seed", "-1"], r"argument --seed: -1 is outside the allowed range"),
        (["--pair", "20"], r"argument --pair: '20' must be 'm,b' \(2 comma-separated numbers\)"),
        (["--pair", "20,1e-300"], r"argument --pair: b 1e-300 is outside"),
        (["--bogus"], r"unrecognized arguments: --bogus \(see prog.py --help\)$"),
    ],
)
def test_cli_errors_are_one_line(argv, match):
    with pytest.raises(cli.UsageError, match=match) as info:
        _parser().parse_args(argv)
    assert "\n" not in str(info.value)


def test_cli_accepts_values_within_bounds_and_says_them_in_help():
    ns = _parser().parse_args(["--m", "0.01", "--n", "0", "--seed", "4294967295", "--pair", "5,41"])
    assert (ns.m, ns.n, ns.seed, ns.pair) == (0.01, 0, 2**32 - 1, (5.0, 41.0))
    text = _parser().format_help()
    assert "allowed: [0.01, 1000] kg (default: 20.0)" in " ".join(text.split())
    conv = cli.from_param(_Human, "m_h")
    assert (conv.lo, conv.hi, conv.unit) == (0.0, 5.0, "kg")
    assert cli.from_param(_Human, "reps") == cli.integer(1, 100)


@pytest.mark.parametrize(
    ("raised", "status", "first"),
    [
        (ConfigError("x.toml: bad key"), 2, "prog.py: error: x.toml: bad key"),
        (
            RunError("blew up"),
            1,
            "prog.py: failed: blew up",
        ),
        (OSError(28, "No space left on device", "/out/a.npz"), 1, "prog.py: failed: No space left"),
        (KeyboardInterrupt(), 130, "prog.py: interrupted (SIGINT); nothing was written"),
        (ZeroDivisionError("oops"), 1, "prog.py: internal error: ZeroDivisionError: oops"),
    ],
)
def test_cli_exit_statuses(capsys, raised, status, first):
    def body():
        raise raised

    interrupts.reset_interrupt()
    assert cli.guarded("prog.py", body) == status
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(first), err
    assert len(err) == 1 or isinstance(raised, ZeroDivisionError)  # a bug: its traceback follows


@pytest.mark.parametrize(
    ("num", "den", "match"),
    [
        ([1.0, 2.0, 3.0, 4.0], [1.0, 2.0], "numerator order 3 > denominator order 1"),
        ([-1.0], [1.0, 1.0], "static gain -1 is outside"),
        ([1e-300], [1.0, 2.0], "static gain 5e-301 is outside"),
        ([1.0], [float("nan"), 1.0], "coefficients must be finite"),
        ([1.0], [1.0], "order 0 is outside"),
    ],
)
def test_implausible_servo_models(num, den, match):
    with pytest.raises(InputError, match=match):
        check_servo("T_2", num, den)
    check_servo("T_2", [25.69, 749.3], [1.0, 29.04, 752.7])  # the paper's T_2


def test_cli_scenario_files(tmp_path):
    conv = cli.scenario("human scenario")
    assert conv("human") == "human"
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\x80\x81")
    empty = tmp_path / "e.toml"
    empty.write_text("# only a comment\n")
    for value, match in (
        ("nope", r"scenarios/nope\.toml: human scenario not found"),
        (str(binary), r"b\.toml: not a text file \(byte 0x80 at offset 0"),
        (str(empty), r"e\.toml: the human scenario is empty"),
        ("human.txt", r"a human scenario is a \.toml file \(the suffix may be left out\)"),
        ("", "is empty"),
    ):
        with pytest.raises(argparse.ArgumentTypeError, match=match):
            conv(value)


def test_own_scenario_files_with_or_without_the_suffix(tmp_path, monkeypatch):
    """A researcher's own file: a path with or without .toml, absolute or relative to the working
    directory; a name of scenarios/ keeps the package's file; another suffix is refused."""
    from cobot_drill.config import resolve_toml
    from cobot_drill.world.human import load_human

    own = tmp_path / "my" / "heavy_human.toml"
    own.parent.mkdir()
    own.write_text("[human]\nm_h = 4.0\n")
    assert load_human(str(own)).m_h == 4.0
    assert load_human(str(own.with_suffix(""))).m_h == 4.0
    monkeypatch.chdir(tmp_path)
    assert load_human("my/heavy_human").m_h == 4.0
    assert resolve_toml("human").parent.name == "scenarios"
    with pytest.raises(ConfigError, match=r"x\.bin: a scenario file ends in \.toml"):
        resolve_toml("/tmp/x.bin")


# --- one range per quantity: the API refuses what the command line refuses, in the same words --
def _api_calls():
    from cobot_drill.experiments.api import run_trial, run_trials
    from cobot_drill.report.maps import predict

    return [
        (lambda: predict("15", 800), r"^m must be a number in \[0\.01, 1000\] kg, got '15'$"),
        (lambda: predict(20, True), r"^b must be a number in \[0\.1, 100000\] N\*s/m, got True$"),
        (lambda: run_trial(20, 900, seed=-1), r"^seed = -1 is outside the allowed range: an int"),
        (lambda: run_trial(20, 900, seed=1.5), r"^seed must be an integer in \[0, 4294967295\]"),
        (lambda: run_trials(20, 900, reps=0), r"^reps = 0 is outside the allowed range"),
    ]  # fmt: skip


@pytest.mark.parametrize("case", range(5))
def test_the_api_checks_types_and_ranges(case):
    call, match = _api_calls()[case]
    with pytest.raises(InputError, match=match):
        call()


def test_mass_beyond_the_range_same_words_from_api_and_command_line():
    from cobot_drill.experiments.api import run_trial
    from cobot_drill.report.maps import predict
    from cobot_drill.run.quantities import ADMITTANCE_MASS

    said = []
    for call in (lambda: predict(1e5, 800), lambda: run_trial(1e5, 800)):
        with pytest.raises(InputError) as info:
            call()
        said.append(str(info.value))
    p = cli.Parser("run_drill.py")
    p.add_argument("--m", type=cli.ADMITTANCE_MASS)  # as run_drill.py's --m
    with pytest.raises(cli.UsageError) as info:
        p.parse_args(["--m", "1e5"])
    said.append(str(info.value))
    assert ADMITTANCE_MASS.bounds == "[0.01, 1000] kg"
    assert all(f"is outside the allowed range {ADMITTANCE_MASS.bounds}" in s for s in said), said


def test_an_integer_too_large_for_a_float_is_outside_the_range_not_an_overflow():
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.run.quantities import ADMITTANCE_MASS

    for v in (10**400, -(10**400)):
        with pytest.raises(InputError, match=r"^m = -?10+ is outside the allowed range \[0\.01"):
            ADMITTANCE_MASS.check(v, "m")
        with pytest.raises(ConfigError, match=r"^AdmittancePair\.m = -?inf is outside the allowed"):
            AdmittancePair(v, 900.0)


def test_the_admittance_pair_reads_the_same_range():
    from cobot_drill.control.admittance import AdmittancePair

    with pytest.raises(ConfigError, match=r"AdmittancePair\.m = 100000\.0 is outside the allowed "
                       r"range \[0\.01, 1000\] kg"):  # fmt: skip
        AdmittancePair(1e5, 900.0)
    assert cli.from_param(AdmittancePair, "b") == cli.ADMITTANCE_DAMPING
