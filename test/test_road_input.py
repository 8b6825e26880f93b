"""The simulator's checks on incoming road samples (no ROS needed)."""

import math

import numpy as np

from fullcar_sim.core.config.corners import CORNERS
from fullcar_sim.core.road.road_input import RoadInput

NAMES = list(CORNERS)


def stamp(k, rate=200):
    return k * 1_000_000_000 // rate


def test_accepts_consecutive_samples_and_reorders_by_name():
    road = RoadInput(200)
    assert road.offer(stamp(0), NAMES, [0.0] * 4) is None
    shuffled = [NAMES[3], NAMES[0], NAMES[2], NAMES[1]]
    assert road.offer(stamp(1), shuffled, [4.0e-3, 1.0e-3, 3.0e-3, 2.0e-3]) is None
    np.testing.assert_array_equal(road.take(0)[1], [1.0e-3, 2.0e-3, 3.0e-3, 4.0e-3])
    assert road.rejected == 0


def test_rejects_each_kind_of_bad_sample_and_counts_it():
    road = RoadInput(200)
    road.offer(stamp(0), NAMES, [0.0] * 4)
    cases = [
        (stamp(1), NAMES, [math.nan, 0, 0, 0], 'non-finite'),
        (stamp(1), NAMES, [math.inf, 0, 0, 0], 'non-finite'),
        (stamp(1), NAMES[:3], [0, 0, 0], 'wrong number of corners'),
        (stamp(1), ['a', 'b', 'c', 'd'], [0, 0, 0, 0], 'unknown joint names'),
        (stamp(0), NAMES, [0, 0, 0, 0], 'duplicate or out-of-order'),
        (stamp(3), NAMES, [0, 0, 0, 0], 'gap in the stamps'),
        (stamp(1) + 1, NAMES, [0, 0, 0, 0], 'off the road grid'),
        (stamp(1), NAMES, [1.5, 0, 0, 0], 'physically absurd'),
    ]
    for when, names, heights, reason in cases:
        assert reason in road.offer(when, names, heights)
    assert road.rejected == len(cases)
    assert road.take(0) is None            # still waiting for a valid sample 1
    assert road.offer(stamp(1), NAMES, [0.01] * 4) is None
    assert road.take(0) is not None


def test_several_intervals_are_taken_at_once_and_only_when_all_are_here():
    road = RoadInput(200)
    for k in range(4):
        assert road.offer(stamp(k), NAMES, [k * 1e-3] * 4) is None
    assert road.covers(0, 3) and not road.covers(0, 4)
    assert road.take(0, 4) is None
    span = road.take(1, 2)
    np.testing.assert_array_equal(span[:, 0], [1e-3, 2e-3, 3e-3])
    assert not road.covers(0, 0)  # consumed
    np.testing.assert_array_equal(road.take(1, 2), span)  # may be taken again
