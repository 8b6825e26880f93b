"""The four corners' names and order, which every array and topic uses."""

from __future__ import annotations

import numpy as np

#: Corner names, in the order used by every array and topic.
CORNERS = ('front_left', 'front_right', 'rear_left', 'rear_right')


def axle_mask(axles: str) -> np.ndarray:
    """Boolean per corner: does this corner belong to ``axles`` (all/front/rear)?"""
    front = np.array([True, True, False, False])
    return {'all': np.ones(4, bool), 'front': front, 'rear': ~front}[axles]
