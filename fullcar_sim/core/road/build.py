"""The road a run's parameters describe: one of the profiles, a CRG file or a
CSV table.  Kept apart from the profiles, which the CRG reader builds on."""

from __future__ import annotations

from typing import Mapping

from .crg import read_crg
from .profiles import BumpRoad, RoadProfile, SineRoad, StepRoad, random_road, read_profile_csv


def build_profile(params: Mapping[str, object], length: float) -> RoadProfile:
    """The profile the parameters describe, defined at least up to ``length`` m."""
    kind = params['profile']
    if kind == 'step':
        return StepRoad(float(params['step_height']), float(params['step_distance']))
    if kind == 'bump':
        return BumpRoad(float(params['bump_height']), float(params['bump_length']),
                        float(params['bump_distance']))
    if kind == 'sine':
        return SineRoad(float(params['sine_amplitude']), float(params['sine_wavelength']))
    if kind == 'iso8608':
        return random_road(length + 1.0, str(params['road_class']), int(params['seed']),
                           bool(params['tracks_correlated']))
    if kind == 'crg':
        road = read_crg(str(params['profile_file']), float(params['track_width']),
                        float(params['crg_lateral_offset']))
        if road.length < length:
            raise ValueError(f'profile_file {params["profile_file"]!r} covers 0 to '
                             f'{road.length:g} m, but the run needs up to {length:g} m '
                             '(speed x duration)')
        return road
    table = read_profile_csv(str(params['profile_file']))
    if table.distance[-1] < length:
        raise ValueError(f'profile_file {params["profile_file"]!r} covers '
                         f'{table.distance[0]:g} to {table.distance[-1]:g} m, but the run '
                         f'needs up to {length:g} m (speed x duration)')
    return table
