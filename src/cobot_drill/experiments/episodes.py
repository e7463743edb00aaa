"""Contact-stability episodes: the trial's admittance loop in sustained contact, B at once on
:class:`~cobot_drill.world.batch.BatchPhysics`; verdict from the sign of the dominant mode's σ
[1/s] after a probing pulse (:class:`Verdict`). Methods and assumptions: docs/episodes.md.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from mujoco import rollout

from cobot_drill import constants as C
from cobot_drill.analysis.modal import ModalError, ModeEstimate, estimate_mode
from cobot_drill.config import DEFAULT_ROBOT, check_params, param
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.jpc import JointPositionController, load_joint_dynamics
from cobot_drill.control.safety import SafetyLimits, StopReason
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError
from cobot_drill.loop.blocks import Recorder
from cobot_drill.loop.diagram import Controller, Diagram
from cobot_drill.loop.world_blocks import BoardContact, PassiveHand
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import Backend, LocalBackend, Progress, chunks
from cobot_drill.run.quantities import EPISODE_DURATION, FEED_FORCE, MIN_FIT_S
from cobot_drill.world.batch import BatchPhysics
from cobot_drill.world.faults import FaultConfig
from cobot_drill.world.human import set_hand_mass
from cobot_drill.world.workpiece import MIN_K_E_N_PER_M, Material, Workpiece

#: Hole used by the episodes (any hole: they are alike).
EPISODE_HOLE = 1


class Verdict(enum.StrEnum):
    """An episode's verdict (docs/episodes.md)."""

    STABLE = "stable"  # σ < 0 beyond its interval
    UNSTABLE = "unstable"  # σ > 0 beyond its interval
    UNDECIDED = "undecided"  # the interval straddles 0, or no mode could be estimated
    LOST_CONTACT = "lost_contact"  # the bit left the board before a linear verdict
    DIVERGED = "diverged"  # the loop drove the reference out of the workspace
    FAILED = "failed"  # non-finite state, or MuJoCo reset the simulation (its state went bad)

    @property
    def stable_side(self) -> bool | None:
        """True for STABLE; False where the response grew (UNSTABLE, DIVERGED, LOST_CONTACT: a 5 N
        pulse on a 20 N feed opens the contact only if it grows); None: nothing can be said."""
        if self is Verdict.STABLE:
            return True
        if self in (Verdict.UNSTABLE, Verdict.DIVERGED, Verdict.LOST_CONTACT):
            return False
        return None


@dataclasses.dataclass(frozen=True)
class EpisodeSpec:
    """One episode: the admittance pair and the coupled impedances."""

    m: float = param(lo=0.0, lo_open=True, hi=1e5, unit="kg")  # admittance mass
    b: float = param(lo=0.0, lo_open=True, hi=1e6, unit="N*s/m")  # admittance damping
    m_h: float = param(0.0, lo=0.0, hi=100.0, unit="kg")  # the hand's mass, damping, stiffness
    b_h: float = param(0.0, lo=0.0, hi=1e4, unit="N*s/m")
    k_h: float = param(0.0, lo=0.0, hi=1e6, unit="N/m")
    k_e: float = param(16599.0, lo=0.0, hi=1e7, unit="N/m")  # the board's (0: no contact)
    seed: int = param(0, lo=0, hi=2**63 - 1)  # of the fault generator (only used with faults)
    band_hz: tuple[float, float] | None = None  # where its mode is looked for (None: settings')

    def __post_init__(self) -> None:
        check_params(self)
        if self.band_hz is not None:
            lo, hi = (float(x) for x in self.band_hz)
            if not 0 < lo < hi:
                raise ConfigError(f"band_hz = {self.band_hz!r} must be (lo, hi), 0 < lo < hi")
            object.__setattr__(self, "band_hz", (lo, hi))

    @property
    def k_eq(self) -> float:
        return self.k_h + self.k_e

    @property
    def pair(self) -> AdmittancePair:
        return AdmittancePair(m=self.m, b=self.b)


@dataclasses.dataclass(frozen=True)
class EpisodeSettings:
    """Shared settings of a batch of episodes (docs/episodes.md)."""

    duration_s: float = param(12.0, **EPISODE_DURATION.meta)  # simulated after taring
    settle_s: float = param(0.05, lo=0.002, hi=2.0, unit="s")  # at rest before taring
    preload_N: float = param(20.0, **FEED_FORCE.meta)  # feed force towards the board (0: none)
    preload_ramp_s: float = param(3.0, lo=0.0, hi=30.0, unit="s")  # its raised-cosine ramp
    pulse_N: float = param(5.0, lo=0.0, hi=100.0, unit="N")  # the probing pulse, start, length
    pulse_at_s: float = param(4.0, lo=0.0, hi=100.0, unit="s")
    pulse_s: float = param(0.02, lo=0.001, hi=1.0, unit="s")
    fit_delay_s: float = param(0.5, lo=0.0, hi=10.0, unit="s")  # fit from this after the pulse
    band_hz: tuple[float, float] = param([0.5, 20.0], lo=0.01, hi=200.0, unit="Hz")  # the mode's
    min_contact_fraction: float = param(0.999, lo=0.0, hi=1.0)  # below it: lost contact
    confidence: float = param(0.95, lo=0.5, hi=0.9999)  # of the σ interval
    faults: FaultConfig = dataclasses.field(default_factory=FaultConfig)  # none by default
    safety: SafetyLimits = dataclasses.field(default_factory=SafetyLimits)  # it only reports
    controller: ControllerSpec | None = None  # None: scenarios/controller.toml

    def __post_init__(self) -> None:
        check_params(self)
        if self.controller is None:
            object.__setattr__(self, "controller", load_controller_spec())
        if self.pulse_at_s < self.preload_ramp_s:
            raise ConfigError(
                f"pulse_at_s = {self.pulse_at_s} s must not come before the feed force has "
                f"ramped up (preload_ramp_s = {self.preload_ramp_s} s)"
            )
        if self.duration_s < self.min_duration_s:
            raise ConfigError(
                f"duration_s = {self.duration_s:g} s leaves "
                f"{self.duration_s - self.fit_start_s:.3g} s to fit the mode after the pulse; "
                f"need at least {MIN_FIT_S:g} s (3 periods at 2 Hz): duration_s >= "
                f"{self.min_duration_s:.4g} s"
            )
        lo, hi = self.band_hz
        if not lo < hi:
            raise ConfigError(f"band_hz = {self.band_hz} must be (lo, hi) with lo < hi")

    @property
    def fit_start_s(self) -> float:
        return self.pulse_at_s + self.pulse_s + self.fit_delay_s

    @property
    def min_duration_s(self) -> float:
        """The shortest episode [s]: the fit's start and :data:`MIN_FIT_S` of fit."""
        return self.fit_start_s + MIN_FIT_S


@dataclasses.dataclass(frozen=True)
class EpisodeResult:
    """Outcome of one episode (docs/episodes.md, "Contact-stability episodes")."""

    spec: EpisodeSpec
    verdict: Verdict
    mode: ModeEstimate | None  # the dominant mode (None: none could be estimated)
    sigma_per_s: float  # its growth rate [1/s] (NaN without a mode)
    f_hz: float  # its frequency [Hz] (NaN without a mode)
    safety_stop: str | None  # the monitor's stop reason (it does not stop the episode)
    safety_stop_time: float | None  # when it fired [s after taring]
    contact_fraction: float  # of the samples after the ramp with the bit on the face (1: no board)
    finite: bool  # every logged value finite
    note: str = ""  # why no mode was estimated, if so

    def as_dict(self) -> dict:
        d = {k: v for k, v in dataclasses.asdict(self).items() if k != "mode"}
        d["verdict"] = self.verdict.value
        if self.mode is not None:
            md = self.mode
            d["mode"] = {
                "sigma_per_s": md.sigma_per_s, "sigma_ci_per_s": list(md.sigma_ci),
                "f_hz": md.f_hz, "f_ci_hz": list(md.f_ci), "damping_ratio": md.damping_ratio,
                "fit_r2": md.fit_r2,
            }  # fmt: skip
        return d


class _Variant:
    """The scene compiled for one (m_h, k_e): the hand's mass in the model, the board's spring."""

    def __init__(self, robot: RobotModel, m_h: float, k_e: float):
        model = robot.new_scene_model()
        self.model = model
        # k_e = 0 (the paper's soft case): no board; the face's spring is removed below.
        self.workpiece = Workpiece(model, Material(name="episode", k_e=max(k_e, MIN_K_E_N_PER_M)))
        if k_e == 0.0:
            model.jnt_stiffness[model.dof_jntid[self.workpiece.dadr]] = 0.0
            model.geom_conaffinity[self.workpiece.geoms] = 0
            model.geom_contype[self.workpiece.geoms] = 0
        set_hand_mass(model, model.body(C.BODY_HAND).id, m_h)


class BatchEpisodeSim:
    """Runs batches of episodes on one process: the scene variants and the controller's fixed
    parts built once, each :meth:`run` its own loop and state; ``nthread``: the physics pool's
    threads (0 or 1: the calling thread)."""

    def __init__(self, robot: RobotModel, nthread: int = 0):
        self.robot = robot
        self.nthread = int(nthread) if nthread and nthread > 1 else 0
        self._pool = rollout.Rollout(nthread=self.nthread)
        self._variants: dict[tuple[float, float], _Variant] = {}
        self.dynamics = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
        self.kin = Kinematics(robot)
        self.p_nom, self.R_nom = self.kin.fk(robot.q_nom, robot.tcp_site)

    def __enter__(self) -> BatchEpisodeSim:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def variant(self, m_h: float, k_e: float) -> _Variant:
        """The scene for (m_h, k_e), compiled on first use (:meth:`new_variant`)."""
        key = (float(m_h), float(k_e))
        v = self._variants.get(key)
        if v is None:
            v = self._variants[key] = self.new_variant(*key)
        return v

    def new_variant(self, m_h: float, k_e: float) -> _Variant:
        return _Variant(self.robot, m_h, k_e)

    def close(self) -> None:
        self._pool.close()

    def run(self, specs: list[EpisodeSpec], settings: EpisodeSettings) -> list[EpisodeResult]:
        """Simulate ``specs`` together and decide each (docs/episodes.md)."""
        if not specs:
            return []
        st, r = settings, self.robot
        diagram = self.diagram(specs, st)
        if st.faults.active:  # an episode's sensor and command faults draw from one generator
            diagram.seed([np.random.default_rng([s.seed, 7]) for s in specs], r.q_nom)
        diagram.settle(r.q_nom, max(1, round(st.settle_s / st.controller.jpc_dt_s)))
        diagram.start(r.q_nom)
        rec = diagram.recorder
        diagram.run(rec.n_max)
        v = rec.series("v")
        fin = np.all(np.isfinite(v), axis=0) & np.all(np.isfinite(rec.series("F_int")), axis=0)
        cont = rec.series("contact")[round(st.preload_ramp_s / st.controller.dt_s) :]
        return [
            self._decide(s, i, v[:, i], cont[:, i], bool(fin[i]), diagram, st)
            for i, s in enumerate(specs)
        ]

    def diagram(self, specs: list[EpisodeSpec], st: EpisodeSettings) -> Diagram:
        """The loop of a batch: the episodes' scene variants at rest at θ_nom on the hole."""
        r, spec_c = self.robot, self.controller_spec(st)
        variants = [self.variant(s.m_h, s.k_e) for s in specs]
        wp = variants[0].workpiece
        datas = []
        for v in variants:
            d = mujoco.MjData(v.model)
            r.place(d, r.q_nom)  # links and, with elastic joints, motors
            wp.select_hole(d, EPISODE_HOLE, teleport=True)
            mujoco.mj_forward(v.model, d)
            datas.append(d)
        physics = BatchPhysics(r, [v.model for v in variants], datas, self._pool, self.nthread)
        jpc = JointPositionController(r, self.dynamics, batch=len(specs))
        if r.elastic:  # the motor encoders beside the links
            jpc.bind_motors(physics.qm_meas, physics.qmd_meas)
        jpc.reset(r.q_nom)
        hand, contact = self.world(variants[0], datas[0], specs, st, spec_c)
        recorder = Recorder(
            ("v", "x", "F_int", "contact", "F_board"), round(st.duration_s / spec_c.dt_s)
        )
        ctrl = Controller(
            spec_c,
            self.kin,
            self.p_nom,
            self.R_nom,
            [s.pair for s in specs],
            st.safety,
            stop_on_safety=False,
            strict_ik=False,
            faults=st.faults,
        )
        return Diagram(
            physics,
            jpc,
            controller=ctrl,
            world=[hand],
            observers=[contact],
            recorder=recorder,
            wrenches={"w_hand": hand.hand},
        )

    def controller_spec(self, st: EpisodeSettings) -> ControllerSpec:
        """The controller of the episodes (the settings')."""
        assert st.controller is not None
        return st.controller

    def world(
        self, v: _Variant, data: mujoco.MjData, specs: list[EpisodeSpec], st: EpisodeSettings,
        spec_c: ControllerSpec,
    ) -> tuple[PassiveHand, BoardContact]:  # fmt: skip
        """The passive hands along the drilling axis and the board's contact of a batch."""
        ax = self.robot.drilling_axis
        x_surface = float(data.site_xpos[v.model.site(C.SITE_BOARD_FRONT).id][ax])
        k_e = np.array([s.k_e for s in specs])
        hand = PassiveHand(
            v.model, [s.m_h for s in specs], [s.b_h for s in specs], [s.k_h for s in specs],
            np.where(k_e > 0, st.preload_N, 0.0), st.preload_ramp_s, st.pulse_N,
            st.pulse_at_s, st.pulse_s, ax, spec_c.dt_s, spec_c.jpc_dt_s,
        )  # fmt: skip
        return hand, BoardContact(x_surface, v.workpiece.qadr[EPISODE_HOLE], k_e)

    def _decide(
        self,
        spec: EpisodeSpec,
        i: int,
        v: np.ndarray,
        contact: np.ndarray,
        finite: bool,
        diagram: Diagram,
        st: EpisodeSettings,
    ) -> EpisodeResult:
        """Episode ``i``'s verdict from its v [m/s] and its contact after the ramp."""
        safety, reset = diagram.safety, bool(diagram.physics.reset[i])
        diverged = bool(diagram.ik.unreachable[i])
        finite = finite and not reset
        stop = safety.stops[i]
        stop_t = None if math.isnan(safety.stop_time[i]) else float(safety.stop_time[i])
        frac = float(np.mean(contact)) if spec.k_e > 0 and contact.size else 1.0
        common = dict(
            spec=spec, safety_stop=None if stop is None else stop.reason.value,
            safety_stop_time=stop_t, contact_fraction=frac, finite=finite,
        )  # fmt: skip

        def no_mode(verdict: Verdict, note: str) -> EpisodeResult:
            return EpisodeResult(verdict=verdict, mode=None, sigma_per_s=math.nan, f_hz=math.nan,
                                 note=note, **common)  # fmt: skip

        if reset:
            return no_mode(Verdict.FAILED, "MuJoCo reset the simulation (its state went bad)")
        fs = st.controller.admittance_rate_hz
        k0 = round(st.fit_start_s * fs)
        k1 = v.size
        notes = []
        if spec.k_e > 0:
            # The linear loop holds while the bit is on the board: a unilateral contact that
            # opens caps the growth (contact is recorded from the end of the feed-force ramp).
            i0 = v.size - contact.size
            lost = np.flatnonzero(~contact[max(0, k0 - i0) :])
            if lost.size:
                k1 = k0 + int(lost[0])
                notes.append(f"contact lost {k1 / fs:.2f} s after taring")
        fast = np.flatnonzero(~(np.abs(v[k0:]) <= st.safety.max_tcp_speed_m_per_s))
        if fast.size and k0 + int(fast[0]) < k1:
            k1 = k0 + int(fast[0])
            notes.append(
                f"TCP faster than {st.safety.max_tcp_speed_m_per_s:g} m/s at {k1 / fs:.2f} s"
            )
        if stop is not None and stop.reason in _ARM_LIMITS and stop_t is not None:
            # ... and while the arm is within its limits (beyond them the real controller stops
            # the arm; the simulated motors saturate): the linear loop ends there.
            k_stop = round(stop_t * fs)
            if k_stop < k1:
                k1 = k_stop
                notes.append(f"{stop.reason.value} at {stop_t:.2f} s")
        if not finite and not diverged and k1 == v.size:
            return no_mode(Verdict.FAILED, "non-finite state")
        if notes:
            notes[-1] += "; mode fitted before"
        note = ", ".join(notes)
        try:
            mode = estimate_mode(v[k0:max(k0, k1)], fs, t0_s=st.fit_start_s,
                                 band_hz=spec.band_hz or st.band_hz,
                                 confidence=st.confidence)  # fmt: skip
        except ModalError as exc:
            verdict = (Verdict.DIVERGED if diverged else
                       Verdict.LOST_CONTACT if notes else Verdict.UNDECIDED)  # fmt: skip
            why = "the reference left the workspace" if diverged else ""
            return no_mode(verdict, "; ".join(filter(None, (why, note, str(exc)))))
        verdict = Verdict(mode.verdict.value)
        if diverged and verdict is not Verdict.UNSTABLE:
            verdict = Verdict.DIVERGED
        elif frac < st.min_contact_fraction and verdict is not Verdict.UNSTABLE:
            # Lost contact without a clear linear growth before it: not a linear-loop verdict.
            verdict = Verdict.LOST_CONTACT
        if diverged:
            note = "; ".join(filter(None, ("the reference left the workspace later", note)))
        return EpisodeResult(verdict=verdict, mode=mode, sigma_per_s=mode.sigma_per_s,
                             f_hz=mode.f_hz, note=note, **common)  # fmt: skip


#: Safety stops beyond which the loop is no longer linear (the arm's and the sensor's limits).
_ARM_LIMITS = (
    StopReason.TORQUE_LIMIT, StopReason.JOINT_SPEED, StopReason.TCP_SPEED,
    StopReason.INTERACTION_FORCE, StopReason.NON_FINITE,
)  # fmt: skip


#: One simulator per (process, kind, thread count), built on first use by :func:`run_cached`.
_SIMS: dict[tuple, BatchEpisodeSim] = {}


def run_cached(
    key: tuple, make: Callable[[], BatchEpisodeSim], specs, settings: EpisodeSettings
) -> list[EpisodeResult]:
    """``specs`` on this process's simulator ``key`` (built by ``make()`` on first use)."""
    sim = _SIMS.get(key)
    if sim is None:
        sim = _SIMS[key] = make()
    return sim.run(list(specs), settings)


def run_episode_chunk(
    chunk: tuple[str, tuple[EpisodeSpec, ...], EpisodeSettings], threads: int
) -> list[EpisodeResult]:
    """A runner task (:mod:`cobot_drill.run.backends`): ``(robot name, specs, settings)`` run on
    this process's simulator with ``threads`` physics threads."""
    robot_name, specs, settings = chunk
    return run_cached((robot_name, int(threads)),
                      lambda: BatchEpisodeSim(load_named_robot(robot_name), nthread=threads),
                      specs, settings)  # fmt: skip


def run_episodes(
    specs: Sequence[EpisodeSpec],
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    chunk_size: int = 160,
    robot: str = DEFAULT_ROBOT,
    progress: Progress | None = None,
    *,
    task: Callable[..., list[EpisodeResult]] = run_episode_chunk,
    head: tuple = (),
) -> list[EpisodeResult]:
    """Run episodes in chunks of ``chunk_size``, each ``task((robot, *head, chunk, settings),
    threads)`` on ``backend`` (default: this process, all cores); results in ``specs``' order."""
    settings = settings or EpisodeSettings()
    backend = backend or LocalBackend()
    parts = chunks(tuple(specs), chunk_size)
    out = backend.map(task, [(robot, *head, c, settings) for c in parts], progress)
    return [r for part in out for r in part]
