"""Checking and buffering the road samples that reach the simulator.

Pure Python, so the rules can be tested without ROS.  A sample is accepted
only if it is the next one on the road grid, names the four corners, holds
finite heights and does not jump by more than :data:`MAX_JUMP` from the
previous sample.  Anything else is rejected with a reason and counted; the
simulator then keeps waiting for a valid sample at the stamp it needs, so it
never runs on invented input.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Optional, Sequence

import numpy as np

from ..config.corners import CORNERS

#: Largest credible change of road height between two samples (m).
MAX_JUMP = 1.0


class RoadInput:
    """The simulator's queue of accepted road samples, indexed on the road grid."""

    def __init__(self, road_rate: int) -> None:
        self.road_rate = int(road_rate)
        self.samples: dict[int, np.ndarray] = {}
        self.last_index = -1
        self._last_heights: Optional[np.ndarray] = None
        self.rejections: Counter[str] = Counter()

    def index_of(self, stamp_ns: int) -> Optional[int]:
        """Road sample index of a stamp, or None when it is off the grid."""
        scaled = stamp_ns * self.road_rate
        return scaled // 1_000_000_000 if scaled % 1_000_000_000 == 0 else None

    def offer(self, stamp_ns: int, names: Sequence[str], heights: Sequence[float]
              ) -> Optional[str]:
        """Accept one sample, or return why it is rejected (and count it)."""
        reason = self._check(stamp_ns, list(names), list(heights))
        if reason is not None:
            self.rejections[reason.split(':')[0]] += 1
            return reason
        order = [list(names).index(c) for c in CORNERS]
        values = np.asarray(heights, dtype=float)[order]
        index = self.index_of(stamp_ns)
        # _check refused a stamp off the grid.
        assert index is not None
        self.samples[index] = values
        self.last_index = index
        self._last_heights = values
        return None

    def _check(self, stamp_ns: int, names: list, heights: list) -> Optional[str]:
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
        if index <= self.last_index:
            return (f'duplicate or out-of-order stamp: sample {index} after '
                    f'{self.last_index}')
        if index > self.last_index + 1:
            return f'gap in the stamps: sample {index}, expected {self.last_index + 1}'
        if self._last_heights is not None:
            jump = float(np.max(np.abs(np.asarray(heights) - self._last_heights)))
            if jump > MAX_JUMP:
                return f'physically absurd height: a jump of {jump:.3g} m in one sample'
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
