"""B single arms side by side, each stepped by its own code (its numbers those it has alone):
the physics' ports (B, ...) over B :class:`~.sim.ArmSimulator` (:class:`ArmBatch`, on up to
:func:`~cobot_drill.run.backends.physics_threads` threads: MuJoCo's step releases the GIL) and the
JPC's over B one-arm controllers (stacked, or else :class:`JPCBatch`: :func:`side_by_side`); a
retired arm is not computed or stepped."""

from __future__ import annotations

import itertools
import operator
import queue
import threading
import weakref
from collections.abc import Callable, Sequence

import numpy as np

from cobot_drill.control.jpc import JointPositionController, JPCError, track_peaks
from cobot_drill.errors import InputError
from cobot_drill.run.backends import physics_threads
from cobot_drill.world.sim import ArmSimulator

#: Fewest live arms per thread (below, handing a tick to a thread costs more than it saves).
MIN_ARMS_PER_THREAD = 8


class ArmBatchError(InputError):
    """Arms of a batch that do not share a layout or a controller."""


class _RowCache:
    """Row views (1, ...) of the last array passed (the loop passes the same arrays every tick)."""

    __slots__ = ("rows", "src")

    def __init__(self) -> None:
        self.src: np.ndarray | None = None
        self.rows: list[np.ndarray] = []

    def of(self, a: np.ndarray) -> list[np.ndarray]:
        if a is not self.src:
            self.src, self.rows = a, [a[i : i + 1] for i in range(a.shape[0])]
        return self.rows


def _serve(todo: queue.SimpleQueue, done: queue.SimpleQueue) -> None:
    """A helper thread: run ``fn(part)`` for every ``(fn, part)`` of ``todo`` until None."""
    while (job := todo.get()) is not None:
        fn, part = job
        try:
            fn(part)
        except BaseException as exc:  # handed to the caller
            done.put(exc)
        else:
            done.put(None)


class _Helpers:
    """``n`` daemon threads beside the caller's (ended when this object is collected)."""

    def __init__(self, n: int):
        self.n = n
        self._todo = [queue.SimpleQueue() for _ in range(n)]
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        for q in self._todo:
            threading.Thread(target=_serve, args=(q, self._done), daemon=True).start()
        self._pending = 0  # jobs handed out whose end was not taken yet
        weakref.finalize(self, lambda qs=self._todo: [q.put(None) for q in qs])

    def run(self, fn: Callable[[list[int]], None], parts: list[list[int]]) -> None:
        """``fn(parts[0])`` on this thread, ``fn(parts[1:])`` on the helpers; the first error.
        A run interrupted while it waited (Ctrl-C) leaves jobs pending: the next waits for them."""
        self._wait()  # an interrupted run's: their ends are not this run's
        for q, part in zip(self._todo, parts[1:], strict=False):
            q.put((fn, part))
            self._pending += 1
        try:
            fn(parts[0])
        finally:
            errors = self._wait()
        for exc in errors:
            if exc is not None:
                raise exc

    def _wait(self) -> list[BaseException | None]:
        """The ends of the pending jobs (None or the error each raised)."""
        ends = []
        while self._pending:
            ends.append(self._done.get())
            self._pending -= 1
        return ends


class ArmBatch:
    """The :class:`~.sim.ArmPhysics` ports of B :class:`~.sim.ArmSimulator` of one layout, each
    live arm stepped by its own ``apply_torques`` (wrenches copied in, state out; :meth:`pull`
    after changing an arm's MjData); ``threads`` at most (None: ``physics_threads()``), at least
    :data:`MIN_ARMS_PER_THREAD` live arms each."""

    def __init__(self, sims: Sequence[ArmSimulator], threads: int | None = None):
        if not sims:
            raise ArmBatchError("a batch needs at least one arm")
        m0, layout = sims[0].model, operator.attrgetter("nq", "nv", "nbody", "nsensordata")
        if any(layout(s.model) != layout(m0) for s in sims):
            raise ArmBatchError("the arms of a batch must share their scene's layout")
        self.sims = tuple(sims)
        self.robot = sims[0].robot
        self.model = m0
        self.batch = B = len(sims)
        n, qa, da = self.robot.n_joints, int(self.robot.qpos_adr[0]), int(self.robot.dof_adr[0])
        self.qpos = np.zeros((B, m0.nq))
        self.q_meas = self.qpos[:, qa : qa + n]
        self.qd_meas = np.zeros((B, n))
        self.sensordata = np.zeros((B, m0.nsensordata))
        self.xfrc = np.zeros((B, m0.nbody, 6))
        self._tau = _RowCache()
        self._live: list[int] = list(range(B))
        # per arm, made once (MjData's arrays stay where they are): its step, (MjData array, port
        # row) of its wrenches, (port row, MjData array) of its state
        self._io = []
        for i, s in enumerate(self.sims):
            d = s.data
            state = (
                (self.qpos[i], d.qpos),
                (self.qd_meas[i], d.qvel[da : da + n]),
                (self.sensordata[i], d.sensordata),
            )
            self._io.append((s.apply_torques, (d.xfrc_applied, self.xfrc[i]), state))
        self.threads = physics_threads() if threads is None else int(threads)
        if self.threads < 1:
            raise ArmBatchError(f"threads = {threads!r} must be >= 1")
        self._helpers: _Helpers | None = None
        self._rows_now: list[np.ndarray] = []
        self.pull()

    def follow(self, live: list[int]) -> None:
        """Step only the arms in ``live`` (the loop's ``Elements.live``, kept)."""
        self._live = live

    def pull(self, i: int | None = None) -> None:
        """Copy arm ``i``'s state (every arm's: None) from its MjData into the ports."""
        for j in range(self.batch) if i is None else (i,):
            _, (xfrc_dst, xfrc), outs = self._io[j]
            for dst, src in outs:
                dst[...] = src
            xfrc[...] = xfrc_dst

    def apply_torques(self, tau: np.ndarray) -> None:
        """Hold ``tau`` (B, n) [N*m] and ``xfrc`` over one 1 ms tick on every live arm."""
        self._rows_now = self._tau.of(tau)
        live = self._live
        t = min(self.threads, len(live) // MIN_ARMS_PER_THREAD)
        if t <= 1:
            self._step(live)
            return
        if self._helpers is None or self._helpers.n < t - 1:
            self._helpers = _Helpers(t - 1)
        cuts = [len(live) * p // t for p in range(t + 1)]
        self._helpers.run(self._step, [live[a:b] for a, b in itertools.pairwise(cuts)])

    def _step(self, arms: list[int]) -> None:
        """One tick of ``arms`` (the torques of :meth:`apply_torques`)."""
        rows, io = self._rows_now, self._io
        for i in arms:
            step, (xfrc_dst, xfrc), outs = io[i]
            xfrc_dst[...] = xfrc
            step(rows[i])
            for dst, src in outs:
                dst[...] = src


class JPCBatch:
    """The JPC's ports (:class:`~cobot_drill.control.jpc.JointPositionController`, (B, n)) over B
    one-arm controllers, each computing its live arm by its own ``compute``."""

    def __init__(self, jpcs: Sequence[JointPositionController]):
        if not jpcs or any(j.batch != 1 or j.n != jpcs[0].n for j in jpcs):
            raise ArmBatchError("a JPC batch needs one-arm controllers of one joint count")
        self.jpcs = tuple(jpcs)
        self.batch = B = len(jpcs)
        self.n = n = jpcs[0].n
        self.dt = jpcs[0].dt
        self.tau_buffer = np.zeros((B, n))
        self.tau_cmd_buffer = np.zeros((B, n))
        self.peaks_buffer = np.zeros((B, 2 * n))  # see JointPositionController.peaks_buffer
        self._caches = (_RowCache(), _RowCache(), _RowCache())
        self._live: list[int] = list(range(B))
        # per arm, made once: its compute, (batch row, its buffer row) of tau and tau_cmd
        self._io = [
            (j.compute, (self.tau_buffer[i], j.tau_buffer[0], self.tau_cmd_buffer[i],
                         j.tau_cmd_buffer[0]))
            for i, j in enumerate(self.jpcs)
        ]  # fmt: skip

    def follow(self, live: list[int]) -> None:
        """Compute only the arms in ``live`` (the loop's ``Elements.live``, kept)."""
        self._live = live

    def compute(self, q_ref: np.ndarray, q: np.ndarray, qd: np.ndarray, j_sample: int = -1) -> None:
        """One 1 ms update of every live arm; inputs (B, n), outputs in the buffers (B, n);
        ``j_sample``: as :meth:`JointPositionController.compute` (every arm's maxima)."""
        c_ref, c_q, c_qd = self._caches
        r, rq, rqd, io = c_ref.of(q_ref), c_q.of(q), c_qd.of(qd), self._io
        for i in self._live:
            compute, (tau, tau_j, tau_cmd, tau_cmd_j) = io[i]
            compute(r[i], rq[i], rqd[i])
            tau[...] = tau_j
            tau_cmd[...] = tau_cmd_j
        if j_sample >= 0:
            track_peaks(self.peaks_buffer, self.tau_cmd_buffer, qd, j_sample == 0)


def side_by_side(
    sims: Sequence[ArmSimulator], jpcs: Sequence[JointPositionController]
) -> tuple[ArmSimulator | ArmBatch, JointPositionController | JPCBatch]:
    """The physics and the JPC of a loop over these arms: one arm itself, else the batches (rigid
    computed-torque controllers of one law stacked, :meth:`JointPositionController.stack`)."""
    if len(sims) != len(jpcs):
        raise ArmBatchError(f"{len(sims)} arms and {len(jpcs)} controllers")
    if len(sims) == 1:
        return sims[0], jpcs[0]
    try:
        jpc = JointPositionController.stack(jpcs)
    except JPCError:
        jpc = JPCBatch(jpcs)
    return ArmBatch(sims), jpc
