"""Blocks with declared rates and ports on a :class:`Bus`, and the one multi-rate scheduler
:class:`Loop` that checks their wiring once and runs them (docs/episodes.md, "The scheduler")."""

from __future__ import annotations

import contextlib
import enum
import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from typing import ClassVar

import numpy as np

from cobot_drill.errors import ConfigError


class BlockTimes:
    """Where a loop's time goes (filled by :meth:`Loop.run` within :func:`timing`): per block
    name (one per class) the wall time in ``update`` [s] and the calls; ``run_s`` the runs' wall
    time [s] (blocks, scheduler, ``done``), ``ticks`` the JPC ticks run."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.run_s = 0.0
        self.ticks = 0


_timing: BlockTimes | None = None


@contextlib.contextmanager
def timing() -> Iterator[BlockTimes]:
    """Time every block of every :meth:`Loop.run` within the ``with`` statement (two
    ``perf_counter`` calls per update: the shares, not the total; untimed outside it)."""
    global _timing
    outer, _timing = _timing, BlockTimes()
    try:
        yield _timing
    finally:
        _timing = outer


class Rate(enum.Enum):
    """When a block updates."""

    SAMPLE = "sample"  # once per admittance sample (the controller rate)
    TICK = "tick"  # once per 1 ms JPC tick


class Elements:
    """Which of the B loops still run: ``mask`` (B,) bools, ``live`` their indices in order (one
    list, changed in place: blocks keep it). A retired loop is held as it was (its physics is not
    stepped, its per-loop blocks skip it) while the others go on."""

    def __init__(self, batch: int):
        self.batch = int(batch)
        self.mask = np.ones(self.batch, dtype=bool)
        self.live: list[int] = list(range(self.batch))

    def restart(self) -> None:
        """Every loop runs again."""
        self.mask[:] = True
        self.live[:] = range(self.batch)

    def retire(self, i: int) -> None:
        """Loop ``i`` stops here."""
        if self.mask[i]:
            self.mask[i] = False
            self.live.remove(i)


class Bus:
    """The signals of one loop: name → array (B, ...); a block creates only its declared outputs
    and reads its declared inputs as read-only views. Scalar float signals are rows of one
    :attr:`arena` (slots, B), so that a recorder copies them in one operation; :attr:`elements`:
    the loops still running (:class:`Elements`)."""

    #: Rows of the arena; scalar float signals beyond them get arrays of their own.
    ARENA_SLOTS = 64

    def __init__(self, batch: int):
        self.batch = int(batch)
        self.elements = Elements(self.batch)
        self._signals: dict[str, np.ndarray] = {}
        self.owner: dict[str, str] = {}
        self.arena = np.zeros((self.ARENA_SLOTS, self.batch))
        self._slots: dict[str, int] = {}
        self._block: Block | None = None  # the block declaring or connecting now

    def _writer(self, name: str, owner: str) -> str:
        b = self._block
        if b is not None:
            if name not in b.outputs:
                raise ConfigError(
                    f"block {b.name} writes {name!r}, which it does not declare as an output"
                )
            owner = b.name
        if name in self._signals:
            raise ConfigError(
                f"signal {name!r} is written by both {self.owner[name]!r} and {owner!r}"
            )
        return owner

    def add(
        self, name: str, shape: tuple[int, ...] = (), dtype: type = float, owner: str = ""
    ) -> np.ndarray:
        """Create signal ``name`` (zeros of shape (B, *shape)) and return it."""
        if shape == () and np.dtype(dtype) == self.arena.dtype:
            return self.add_rows((name,), owner)[0]
        return self.alias(name, np.zeros((self.batch, *shape), dtype=dtype), owner)

    def add_rows(self, names: Sequence[str], owner: str = "") -> np.ndarray:
        """Create the scalar float signals ``names`` as the rows of one (len(names), B) array
        (consecutive arena rows while there is room) and return it: one argument for a kernel."""
        owners = [self._writer(name, owner) for name in names]
        if len(set(names)) != len(names):
            raise ConfigError(f"signals {tuple(names)} repeat a name")
        i = len(self._slots)
        if i + len(names) <= len(self.arena):
            rows = self.arena[i : i + len(names)]
            for j, name in enumerate(names):
                self._slots[name] = i + j
        else:
            rows = np.zeros((len(names), self.batch))
        for name, row, who in zip(names, rows, owners, strict=True):
            self._signals[name] = row
            self.owner[name] = who
        return rows

    def slot(self, name: str) -> int | None:
        """The arena row of signal ``name``, or None (not a scalar float of add or add_rows)."""
        return self._slots.get(name)

    def alias(self, name: str, array: np.ndarray, owner: str = "") -> np.ndarray:
        """Register an existing array (e.g. a view of the physics' state) as signal ``name``."""
        owner = self._writer(name, owner)
        if array.shape[0] != self.batch:
            raise ConfigError(f"signal {name!r} has batch {array.shape[0]}, the loop {self.batch}")
        self._signals[name] = array
        self.owner[name] = owner
        return array

    def __getitem__(self, name: str) -> np.ndarray:
        b = self._block
        if b is not None and name not in b.inputs:
            raise ConfigError(
                f"block {b.name} reads {name!r}, which it does not declare as an input"
            )
        try:
            view = self._signals[name].view()
        except KeyError:
            raise ConfigError(
                f"no signal {name!r} on the bus; signals: {', '.join(sorted(self._signals))}"
            ) from None
        view.flags.writeable = False
        return view

    def __contains__(self, name: str) -> bool:
        return name in self._signals

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._signals)


class Block:
    """A discrete-time block: a rate, declared ports, :meth:`update`. Outputs in :attr:`states`
    are its state: a block before it reads the last update's value. It reads no other block's
    private fields."""

    rate: ClassVar[Rate] = Rate.SAMPLE
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    states: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return type(self).__name__

    def declare(self, bus: Bus) -> None:
        """Create the outputs on ``bus``."""

    def connect(self, bus: Bus) -> None:
        """Keep references to the inputs (every block has declared its outputs by now)."""

    def reset(self) -> None:
        """Return to the initial state (before a run)."""

    def rest(self) -> None:
        """Set the outputs the world holds at rest (before the settle phase)."""

    def start(self) -> None:
        """Begin the run from the tared state (after :meth:`reset`)."""

    def update(self, k: int, j: int) -> None:
        """Advance: sample ``k`` (and tick ``j`` within it, for tick blocks)."""
        raise NotImplementedError


class Loop:
    """The multi-rate scheduler of B loops run together (``blocks`` in update order per rate);
    ConfigError on bad wiring: a signal written twice or undeclared, an input nobody writes or
    undeclared, or an input read before it is written within a rate (unless the writer's state)."""

    def __init__(self, blocks: Sequence[Block], ticks_per_sample: int, batch: int):
        self.bus = bus = Bus(batch)
        self.elements = bus.elements
        self.blocks = tuple(blocks)
        for b in self.blocks:
            bus._block = b
            b.declare(bus)
            missing = [o for o in b.outputs if o not in bus]
            if missing:
                raise ConfigError(f"block {b.name} declares outputs it did not create: {missing}")
        for b in self.blocks:
            missing = [i for i in b.inputs if i not in bus]
            if missing:
                raise ConfigError(f"block {b.name} reads {missing[0]!r}, which no block writes")
            bus._block = b
            b.connect(bus)
        bus._block = None
        self._check_wiring()
        self.sample_blocks = tuple(b for b in self.blocks if b.rate is Rate.SAMPLE)
        self.tick_blocks = tuple(b for b in self.blocks if b.rate is Rate.TICK)
        self.ticks_per_sample = int(ticks_per_sample)
        self.k = 0

    def _check_wiring(self) -> None:
        written = {rate: set() for rate in Rate}
        producers = {o: b for b in self.blocks for o in b.outputs}
        for b in self.blocks:
            for name in b.inputs:
                p = producers[name]
                if p is b or name in p.states:
                    continue
                if p.rate is b.rate and name not in written[b.rate]:
                    raise ConfigError(
                        f"block {b.name} reads {name!r} before {p.name} writes it; reorder them"
                    )
            written[b.rate].update(b.outputs)

    def reset(self) -> None:
        for b in self.blocks:
            b.reset()
        self.k = 0

    def run(self, n_samples: int, done: Callable[[int], bool] | None = None) -> int:
        """Run up to ``n_samples`` admittance samples; after each sample's blocks, ``done(k)``
        may end the run before its ticks. Returns the number of samples run."""
        times, t_run = _timing, time.perf_counter()
        samples = [b.update if times is None else _timed(b, times) for b in self.sample_blocks]
        ticks = [b.update if times is None else _timed(b, times) for b in self.tick_blocks]
        tick_range = range(self.ticks_per_sample)
        k = self.k
        end = k + n_samples
        stopped = False  # by done(k), before the last sample's ticks
        while k < end:
            for update in samples:
                update(k, 0)
            if done is not None and done(k):
                k += 1
                stopped = True
                break
            for j in tick_range:
                for update in ticks:
                    update(k, j)
            k += 1
        if times is not None:
            times.run_s += time.perf_counter() - t_run
            times.ticks += (k - self.k - stopped) * self.ticks_per_sample
        ran = k - self.k
        self.k = k
        return ran


def _timed(block: Block, times: BlockTimes) -> Callable[[int, int], None]:
    """``block.update``, timed into ``times`` (see :func:`timing`)."""
    name, update, clock = block.name, block.update, time.perf_counter
    seconds, calls = times.seconds, times.calls

    def timed(k: int, j: int) -> None:
        t0 = clock()
        update(k, j)
        seconds[name] += clock() - t0
        calls[name] += 1

    return timed
