"""Holding the CPU wake-up latency limit (fullcar_sim/io/realtime.py)."""

import os

import pytest

from fullcar_sim.io.realtime import CPU_LATENCY_FILE, CpuLatencyHold, current_limit_us

WRITABLE = os.access(CPU_LATENCY_FILE, os.W_OK)


def test_a_limit_that_cannot_be_held_says_why(tmp_path):
    missing = tmp_path / 'no_such_qos_file'
    hold = CpuLatencyHold(0, path=str(missing))
    assert not hold.held
    assert 'cpu_latency_limit=0 us could not be held' in hold.problem
    assert str(missing) in hold.problem
    hold.release()          # harmless when nothing is held


@pytest.mark.skipif(not WRITABLE, reason=f'no write access to {CPU_LATENCY_FILE}')
def test_the_limit_holds_while_open_and_ends_with_release():
    before = current_limit_us()
    hold = CpuLatencyHold(0)
    assert hold.held and hold.problem is None
    assert current_limit_us() == 0
    hold.release()
    assert current_limit_us() == before
