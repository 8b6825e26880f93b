"""Checking and buffering the road samples that reach the simulator.

Pure Python, so the rules can be tested without ROS.  A sample is accepted
only if it lies on the road grid, names the four corners, holds finite
heights and does not jump by more than :data:`MAX_JUMP` from the sample
before it.  Anything else is rejected with a reason and counted; the
simulator then keeps waiting for a valid sample at the stamp it needs, so it
never runs on invented input.

Samples may arrive out of order: a reader that matches the road writer in
the middle of a burst receives the writer's history (the samples before it
matched) after the live ones.  A valid sample ahead of the next one is held
until the samples before it have come, and is checked against them then.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Optional, Sequence

import numpy as np

from .model import CORNERS

#: Largest credible change of road height between two samples (m).
MAX_JUMP = 1.0


class RoadInput:
    """The simulator's queue of accepted road samples, indexed on the road grid."""

    def __init__(self, road_rate: int, max_ahead: int) -> None:
        """``max_ahead``: how far past the next sample one may be held, in
        samples (what the writer can have published ahead of a reader).
        """
        self.road_rate = int(road_rate)
        self.max_ahead = int(max_ahead)
        self.samples: dict[int, np.ndarray] = {}
        self.last_index = -1
        self._last_heights: Optional[np.ndarray] = None
        self._ahead: dict[int, np.ndarray] = {}
        self.rejections: Counter[str] = Counter()

    def index_of(self, stamp_ns: int) -> Optional[int]:
        """Road sample index of a stamp, or None when it is off the grid."""
        scaled = stamp_ns * self.road_rate
        return scaled // 1_000_000_000 if scaled % 1_000_000_000 == 0 else None

    def offer(self, stamp_ns: int, names: Sequence[str], heights: Sequence[float]
              ) -> Optional[str]:
        """Accept one sample, or return why it is rejected (and count it).

        A held sample that fails its check once the samples before it have
        come is rejected too: the reason returned is then its own.
        """
        reason = self._check_form(stamp_ns, list(names), list(heights))
        if reason is None:
            index = self.index_of(stamp_ns)
            values = np.asarray(heights, dtype=float)[[list(names).index(c) for c in CORNERS]]
            if index > self.last_index + 1:
                self._ahead[index] = values
                return None
            reason = self._append(index, values)
            while reason is None and self.last_index + 1 in self._ahead:
                held = self.last_index + 1
                problem = self._append(held, self._ahead.pop(held))
                if problem is not None:
                    return self._reject(f'{problem} (sample {held}, held until then)')
        return None if reason is None else self._reject(reason)

    def _reject(self, reason: str) -> str:
        self.rejections[reason.split(':')[0]] += 1
        return reason

    def _check_form(self, stamp_ns: int, names: list, heights: list) -> Optional[str]:
        if len(heights) != 4 or len(names) != 4:
            return (f'wrong number of corners: {len(names)} names and {len(heights)} '
                    f'heights, expected 4 ({", ".join(CORNERS)})')
        if sorted(names) != sorted(CORNERS):
            return f'unknown joint names: {names}, expected {list(CORNERS)}'
        if not all(math.isfinite(h) for h in heights):
            return f'non-finite height: {heights}'
        index = self.index_of(stamp_ns)
        if index is None:
            return (f'stamp off the road grid: {stamp_ns} ns is not a multiple of '
                    f'1/{self.road_rate} s')
        if index <= self.last_index or index in self._ahead:
            return (f'duplicate or out-of-order stamp: sample {index} after '
                    f'{self.last_index}')
        if index > self.last_index + 1 + self.max_ahead:
            return (f'too far ahead: sample {index}, while the next expected is '
                    f'{self.last_index + 1} (at most {self.max_ahead} ahead are held)')
        return None

    def _append(self, index: int, values: np.ndarray) -> Optional[str]:
        """Store the next sample, unless it jumps from the one before it."""
        if self._last_heights is not None:
            jump = float(np.max(np.abs(values - self._last_heights)))
            if jump > MAX_JUMP:
                return f'physically absurd height: a jump of {jump:.3g} m in one sample'
        self.samples[index] = values
        self.last_index = index
        self._last_heights = values
        return None

    def covers(self, index: int, intervals: int = 1) -> bool:
        """Whether samples ``index`` .. ``index + intervals`` are all here."""
        return all(k in self.samples for k in range(index, index + intervals + 1))

    def take(self, index: int, intervals: int = 1) -> Optional[np.ndarray]:
        """Samples ``index`` .. ``index + intervals`` (intervals + 1, 4), or None
        unless all of them are here.

        Samples before ``index`` are dropped: they are consumed.  The ones
        returned stay until a later call, so a run that fails on them can
        be taken again.
        """
        if not self.covers(index, intervals):
            return None
        for old in [k for k in self.samples if k < index]:
            del self.samples[old]
        return np.vstack([self.samples[k] for k in range(index, index + intervals + 1)])

    @property
    def rejected(self) -> int:
        """Total number of rejected samples."""
        return sum(self.rejections.values())
