"""What a thread was doing while it was late: its Python stack, sampled.  No ROS.

The simulator's stall log says how a late stepping's time went (ran, waited
for a core, slept) but not on what.  A :class:`StallSampler` sleeps until the
watched thread's next deadline; if the thread has not moved the deadline by
then, it samples the thread's stack every ``interval`` until it does, so
only a late thread is ever sampled and an on-time run costs one wake-up per
deadline at most.  A thread inside a C call that holds the GIL cannot be
sampled until the call returns: the sample then names the Python line that
made the call.
"""

from __future__ import annotations

import sys
import threading
import time
import traceback
from collections import Counter
from types import FrameType
from typing import Optional


def stack_text(frame: Optional[FrameType], depth: int) -> str:
    """The innermost ``depth`` frames of ``frame``, innermost first:
    ``function (file:line) < caller (file:line) < ...``."""
    frames = traceback.extract_stack(frame)[-depth:]
    return ' < '.join(f'{f.name} ({f.filename.rsplit("/", 1)[-1]}:{f.lineno})'
                      for f in reversed(frames))


class StallSampler:
    """Samples the stack of thread ``thread_id`` while it is past its deadline."""

    def __init__(self, thread_id: int, interval: float = 0.005, depth: int = 6) -> None:
        self.thread_id = thread_id
        self.interval = interval
        self.depth = depth
        self._deadline = float('inf')
        self._samples: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._moved = threading.Event()
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name='stall_sampler', daemon=True)
        self._thread.start()

    def expect(self, deadline: float) -> None:
        """The watched thread's next deadline (``time.monotonic()`` s).  No sample
        taken for an earlier deadline is kept after this returns."""
        with self._lock:
            earlier = deadline < self._deadline
            self._deadline = deadline
        # A later deadline needs no wake-up: the sampler finds it when it wakes for
        # the earlier one.  So a run as fast as possible never wakes it.
        if earlier:
            self._moved.set()

    @property
    def pending(self) -> int:
        """How many samples :meth:`take` would return."""
        with self._lock:
            return sum(self._samples.values())

    def take(self) -> list[tuple[str, int]]:
        """The stacks sampled since the last call, most frequent first, and forget them."""
        with self._lock:
            if not self._samples:
                return []
            samples, self._samples = self._samples, Counter()
        return samples.most_common()

    def stop(self) -> None:
        """End the sampling thread."""
        self._stopped = True
        self._moved.set()
        self._thread.join(timeout=1.0)

    def _run(self) -> None:
        while not self._stopped:
            deadline = self._deadline
            wait = deadline - time.monotonic()
            if wait > 0.0:
                self._moved.wait(min(wait, 3600.0))
                self._moved.clear()
                continue
            frame = sys._current_frames().get(self.thread_id)
            if frame is not None:
                text = stack_text(frame, self.depth)
                with self._lock:
                    if self._deadline == deadline:   # still late for the same deadline
                        self._samples[text] += 1
            del frame
            self._moved.wait(self.interval)
            self._moved.clear()
