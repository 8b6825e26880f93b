"""Commands of an external suspension or torque controller, and when each one
acts.  No ROS.

The one timing rule that the simulator node, the in-process controller of
:func:`fullcar_sim.core.sim.integrator.simulate` and the tests share: the command
that answers output sample ``k`` (stamped ``t_k``) acts over ``[t_k+1, t_k+2)``,
one publish period later, and is held until the next one; before the first
command the force is zero (and the torques are the driver's split).  In
physics steps, with ``E`` steps per output sample, command ``k`` acts from step
``(k + 1) E`` on.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

import numpy as np

from ..config.corners import CORNERS
from ..config.run_config import RunConfig
from ..vehicle.model import CMD_FORCE, CMD_TORQUE, N_COMMAND


@dataclass(frozen=True)
class CommandKind:
    """What one kind of external controller commands: the parameter that makes
    its law external, the one its commands are clipped to, and what acts before
    its first command and once it has fallen silent."""

    setting: str
    limit: str
    fallback: float


#: The external controllers by what they command: the suspension's corner
#: forces (none: no force) and the wheel torques (NaN: the driver's split).
COMMAND_KINDS: dict[str, CommandKind] = {
    'suspension': CommandKind('suspension_control', 'actuator_force_limit', 0.0),
    'torque': CommandKind('torque_control', 'motor_torque_max', math.nan)}


def external_kinds(config: RunConfig) -> tuple[str, ...]:
    """The kinds of :data:`COMMAND_KINDS` that ``config`` takes from outside."""
    return tuple(kind for kind, spec in COMMAND_KINDS.items()
                 if config.value(spec.setting) == 'external')


class CommandInput:
    """The commands received so far, checked as they arrive.

    ``out_every`` is the physics steps per output sample at ``physics_rate``,
    ``limit`` the actuator's force limit (N).  A command beyond the limit is clipped and
    counted; one with a non-finite force, a missing corner or a stamp that is
    not an output sample's (or is of a sample not yet published) is refused
    and counted by reason, and changes nothing.
    """

    def __init__(self, out_every: int, physics_rate: int, limit: float) -> None:
        self.out_every = out_every
        self.physics_rate = physics_rate
        self.limit = limit
        #: Command k (the answer to output sample k), by k.
        self.commands: dict[int, np.ndarray] = {}
        self.latest = -1
        self.clipped = 0
        self.rejections: Counter[str] = Counter()

    @property
    def rejected(self) -> int:
        """How many commands were refused."""
        return sum(self.rejections.values())

    def offer(self, stamp_ns: int, names: Sequence[str], efforts: Iterable[float],
              published_ns: int) -> Optional[str]:
        """Take a command answering the sample stamped ``stamp_ns``; return why it is
        refused, or None.  ``published_ns`` is the stamp of the newest sample out."""
        # A JointState's arrays may be shorter than its names: a corner left without
        # a value is refused below as missing.
        forces = dict(zip(names, efforts, strict=False))
        missing = [c for c in CORNERS if c not in forces]
        reason = None
        if missing:
            reason = 'missing corner'
            detail = f'no force for {", ".join(missing)}'
        elif not all(math.isfinite(forces[c]) for c in CORNERS):
            reason = 'not finite'
            detail = f'a force is not finite: {[forces[c] for c in CORNERS]}'
        index = self.sample_index(stamp_ns)
        if reason is None and (index is None or stamp_ns > published_ns):
            reason = 'stamp not of a published sample'
            detail = (f'stamp {stamp_ns} ns answers no published output sample (the newest '
                      f'is {published_ns} ns)')
        if reason is not None or index is None:
            self.rejections[reason or 'stamp not of a published sample'] += 1
            return detail
        wanted = np.array([float(forces[c]) for c in CORNERS])
        command = np.clip(wanted, -self.limit, self.limit)
        if np.any(command != wanted):
            self.clipped += 1
        if index > self.latest:
            self.commands[index] = command
            self.latest = index
        return None

    def sample_index(self, stamp_ns: int) -> Optional[int]:
        """The index k of the output sample stamped ``stamp_ns``, or None."""
        index = round(stamp_ns * self.physics_rate / (1e9 * self.out_every))
        exact = index * self.out_every * 1_000_000_000 // self.physics_rate == stamp_ns
        return index if exact and index >= 0 else None

    def answered(self, end_step: int) -> bool:
        """Whether every command that acts on the steps before ``end_step`` has come."""
        return needed(end_step, self.out_every) <= self.latest

    def schedule(self, first_step: int, steps: int, before: float = 0.0) -> np.ndarray:
        """The command (steps, 4) on each physics step from ``first_step``: the newest
        one whose time has come; ``before`` before the first."""
        return schedule(self.commands, first_step, steps, self.out_every, before)

    def forget_before(self, step: int) -> None:
        """Drop the commands that no step from ``step`` on can use."""
        current = max([k for k in self.commands if (k + 1) * self.out_every <= step],
                      default=None)
        for k in [k for k in self.commands if current is not None and k < current]:
            del self.commands[k]


def kernel_commands(steps: int, forces: Optional[np.ndarray] = None,
                    torques: Optional[np.ndarray] = None) -> np.ndarray:
    """The kernel's command rows (steps, :data:`~fullcar_sim.core.vehicle.model.N_COMMAND`):
    the corner forces (N; zero where not given) and the wheel torques (N m; NaN
    where not given, so that the driver's split acts)."""
    rows = np.full((steps, N_COMMAND), np.nan)
    rows[:, CMD_FORCE:CMD_FORCE + 4] = 0.0 if forces is None else forces
    if torques is not None:
        rows[:, CMD_TORQUE:CMD_TORQUE + 4] = torques
    return rows


def needed(end_step: int, out_every: int) -> int:
    """The newest command that acts on a step before ``end_step`` (-1: none)."""
    return (end_step - 1) // out_every - 1


def schedule(commands: dict[int, np.ndarray], first_step: int, steps: int,
             out_every: int, before: float = 0.0) -> np.ndarray:
    """The command on each of ``steps`` physics steps from ``first_step`` (see the
    module's timing rule) of the commands by sample index; ``before`` before the
    first (0: no force; NaN: no torque, the driver's split acts)."""
    forces = np.full((steps, 4), before)
    order = sorted(commands)
    for k, following in itertools.zip_longest(order, order[1:]):
        start = max((k + 1) * out_every - first_step, 0)
        stop = steps if following is None else min((following + 1) * out_every - first_step,
                                                   steps)
        if start < stop:
            forces[start:stop] = commands[k]
    return forces


class ControllerLink:
    """The simulator's side of an external controller, without ROS.

    In lockstep (``controller_in_loop``) :meth:`allows` holds every step whose
    command has not come; otherwise the steps go on with whatever has come and
    fall back to ``fallback`` after ``timeout`` seconds (wall) without a command:
    no force for a suspension controller, NaN (the driver's split) for a torque
    controller.
    The latency of each command (from its sample's publication to its
    arrival, wall time) is kept for the statistics.
    """

    def __init__(self, out_every: int, physics_rate: int, limit: float, lockstep: bool,
                 timeout: float, fallback: float = 0.0) -> None:
        self.input = CommandInput(out_every, physics_rate, limit)
        self.fallback = fallback
        self.lockstep = lockstep
        self.timeout = timeout
        self.published_ns = -1
        self._published_at: dict[int, float] = {}
        self.latencies: list[float] = []
        self._last_arrival: Optional[float] = None
        #: Whether the last advance was held for a command, or fell back to passive.
        self.waiting = False
        self.fallen_back = False

    def published(self, stamp_ns: int, wall: float) -> None:
        """An output sample went out at ``wall`` (s)."""
        self.published_ns = stamp_ns
        self._published_at[stamp_ns] = wall
        if len(self._published_at) > 4096:
            for old in sorted(self._published_at)[:2048]:
                del self._published_at[old]

    def arrived(self, stamp_ns: int, names: Sequence[str], efforts: Sequence[float],
                wall: float) -> Optional[str]:
        """A command came at ``wall`` (s); returns why it is refused, or None."""
        reason = self.input.offer(stamp_ns, names, efforts, self.published_ns)
        if reason is None:
            self._last_arrival = wall
            self.fallen_back = False
            sent = self._published_at.get(stamp_ns)
            if sent is not None:
                self.latencies.append(wall - sent)
        return reason

    def allows(self, end_step: int) -> bool:
        """Whether the steps before ``end_step`` may run now."""
        self.waiting = self.lockstep and not self.input.answered(end_step)
        return not self.waiting

    def forces(self, first_step: int, steps: int, wall: float) -> np.ndarray:
        """The commands on ``steps`` physics steps from ``first_step``; the link's
        ``fallback`` (no force, or for torques NaN: the driver's split) before the
        first and once fallen back."""
        self.input.forget_before(first_step)
        late = self._last_arrival is not None and wall - self._last_arrival > self.timeout
        if not self.lockstep and late:
            self.fallen_back = True
            return np.full((steps, 4), self.fallback)
        return self.input.schedule(first_step, steps, self.fallback)

    def latency_ms(self) -> Optional[dict[str, float]]:
        """p50, p99 and max of the commands' latency (ms), once there are any."""
        if not self.latencies:
            return None
        values = np.array(self.latencies) * 1e3
        return {'p50': float(np.percentile(values, 50)),
                'p99': float(np.percentile(values, 99)), 'max': float(values.max())}
