"""The study's road scenarios and the short road titles of its plots.

Shared by the study (:mod:`fullcar_sim.app.study`), the search
(:mod:`fullcar_sim.app.optimize`) and the sweep command, below all of them.
"""

from __future__ import annotations

from typing import Mapping

from ..core.config.schema import Value

#: Scenario overrides on top of the case's configuration.
SCENARIOS: dict[str, dict[str, Value]] = {
    'step': {'profile': 'step', 'duration': 5.0},
    'iso8608': {'profile': 'iso8608', 'road_class': 'C', 'speed': 20.0, 'duration': 20.0},
}


def road_title(params: Mapping[str, Value], with_speed: bool = True) -> str:
    """A short name of the road a run drives on, for plot titles, with its speed
    unless ``with_speed`` is false (a speed sweep)."""
    where = f"at {float(params['speed']):g} m/s" if with_speed else 'over speed'
    if params['profile'] == 'iso8608':
        return f"ISO 8608 class {params['road_class']} {where}"
    return f"{params['profile']} road {where}"
