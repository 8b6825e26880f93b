"""The stall sampler: a late thread's stack, sampled; an on-time one, never."""

import threading
import time

from fullcar_sim.core.runtime.sampler import StallSampler
from fullcar_sim.core.runtime.timing import Stall


def busy_for(seconds, until=lambda: False):
    """Keep this thread on a core for ``seconds``, or until ``until()`` (a stand-in
    for a long callback)."""
    end = time.monotonic() + seconds
    total = 0
    while time.monotonic() < end and not until():
        total += 1
    return total


def test_a_thread_past_its_deadline_is_found_in_the_function_it_is_stuck_in():
    sampler = StallSampler(threading.get_ident(), interval=0.002)
    try:
        sampler.expect(time.monotonic())        # due now: from here on, it is late
        # On a loaded machine the sampler's thread may wait long for a core.
        busy_for(60.0, until=lambda: sampler.pending >= 5)
        stacks = sampler.take()
        assert sum(count for _, count in stacks) >= 5
        for stack, _ in stacks:              # innermost first: in busy_for, called by this test
            assert 'busy_for (test_sampler.py:' in stack
            assert 'test_a_thread_past_its_deadline' in stack.split('busy_for', 1)[1]
        sampler.expect(time.monotonic() + 3600.0)   # on time again
        sampler.take()
        busy_for(0.05)
        assert sampler.take() == []
    finally:
        sampler.stop()


def test_a_stall_names_where_its_thread_was():
    stall = Stall(0.1, 19.8, 'wake', 0.11, 0.004, 0.0, (('busy_for (a.py:3) < f (b.py:9)', 40),))
    assert stall.text().endswith('while late it was in busy_for (a.py:3) < f (b.py:9) (40x))')
