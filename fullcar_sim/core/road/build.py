"""The road a run's parameters describe: one of the profiles, a CRG file or a
CSV table.  Kept apart from the profiles, which the CRG reader builds on."""

from __future__ import annotations

import numpy as np

from ..config.run_config import RoadSection, RunConfig
from .crg import read_crg
from .profiles import (
    BumpRoad,
    RoadProfile,
    SineRoad,
    StepRoad,
    corner_heights,
    random_road,
    read_profile_csv,
)


def build_profile(road: RoadSection, length: float, track_width: float) -> RoadProfile:
    """The profile of a run's ``road`` section, defined at least up to ``length`` m;
    ``track_width`` (m) places the wheels' tracks on a CRG road's surface."""
    kind = road.profile
    if kind == 'step':
        return StepRoad(road.step_height, road.step_distance)
    if kind == 'bump':
        return BumpRoad(road.bump_height, road.bump_length, road.bump_distance)
    if kind == 'sine':
        return SineRoad(road.sine_amplitude, road.sine_wavelength)
    if kind == 'iso8608':
        return random_road(length + 1.0, road.road_class, road.seed, road.tracks_correlated)
    if kind == 'crg':
        crg = read_crg(road.profile_file, track_width, road.crg_lateral_offset)
        if crg.length < length:
            raise ValueError(f'profile_file {road.profile_file!r} covers 0 to '
                             f'{crg.length:g} m, but the run needs up to {length:g} m '
                             '(speed x duration)')
        return crg
    table = read_profile_csv(road.profile_file)
    if table.distance[-1] < length:
        raise ValueError(f'profile_file {road.profile_file!r} covers '
                         f'{table.distance[0]:g} to {table.distance[-1]:g} m, but the run '
                         f'needs up to {length:g} m (speed x duration)')
    return table


def run_profile(config: RunConfig) -> RoadProfile:
    """The road a run is built on: its road section over the run's
    :attr:`~fullcar_sim.core.config.run_config.RunConfig.road_length`."""
    return build_profile(config.road, config.road_length, config.vehicle.track_width)


def road_samples(profile: RoadProfile, road: RoadSection, first: int, count: int,
                 wheelbase: float) -> np.ndarray:
    """Road samples ``first`` .. ``first+count-1`` (count, 4) at constant ``speed``.

    Sample k is the road under each wheel at sim time ``k / road_rate``; the
    road node publishes exactly these values.
    """
    time = (first + np.arange(count)) / float(road.road_rate)
    return corner_heights(profile, road.speed * time, wheelbase)
