"""Road profiles along the road, for a left and a right track.

Distances are measured along the road from the front axle's start position:
the front wheels are at ``d`` and the rear wheels, one wheelbase behind, at
``d - wheelbase``, so the rear wheels meet the same profile one wheelbase
later.  Heights are in metres, positive up.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

#: ISO 8608 Table: geometric mean of Gd(n0) per class (m^3), n0 = 0.1 cycles/m.
ISO8608_GD0 = {cls: 16e-6 * 4.0 ** i for i, cls in enumerate('ABCDEFGH')}
ISO8608_N0 = 0.1
ISO8608_WAVINESS = 2.0
#: Spatial-frequency band of the ISO 8608 classification (cycles/m).
ISO8608_BAND = (0.011, 2.83)
#: Grid spacing of generated random roads (m); well below the shortest wavelength.
RANDOM_ROAD_SPACING = 0.05
#: A random road fades in over this distance (m) so the car starts on level road.
RANDOM_ROAD_FADE_IN = 10.0


class RoadProfile(Protocol):
    """A road: heights (m) of a track (0 left, 1 right) at distances (m)."""

    def heights(self, distance: np.ndarray, track: int) -> np.ndarray:
        """Heights at ``distance`` on ``track``."""


@dataclass(frozen=True)
class StepRoad:
    """A step of ``height`` at ``distance`` on both tracks."""

    height: float
    distance: float

    def heights(self, distance: np.ndarray, track: int) -> np.ndarray:
        """Heights at ``distance`` on ``track``."""
        return np.where(distance >= self.distance, self.height, 0.0)


@dataclass(frozen=True)
class BumpRoad:
    """A raised-cosine bump (or pothole, with negative height) on both tracks."""

    height: float
    length: float
    distance: float

    def heights(self, distance: np.ndarray, track: int) -> np.ndarray:
        """Heights at ``distance`` on ``track``."""
        phase = (distance - self.distance) / self.length
        inside = (phase >= 0.0) & (phase <= 1.0)
        return np.where(inside, 0.5 * self.height * (1.0 - np.cos(2.0 * np.pi * phase)), 0.0)


@dataclass(frozen=True)
class SineRoad:
    """A sine road that starts at distance 0, the same on both tracks."""

    amplitude: float
    wavelength: float

    def heights(self, distance: np.ndarray, track: int) -> np.ndarray:
        """Heights at ``distance`` on ``track``."""
        wave = self.amplitude * np.sin(2.0 * np.pi * distance / self.wavelength)
        return np.where(distance >= 0.0, wave, 0.0)


@dataclass(frozen=True)
class TabulatedRoad:
    """Heights given at increasing distances, linearly interpolated.

    Before the first distance the first height holds; past the last distance
    the road is undefined, which :func:`build_profile` checks up front.
    """

    distance: np.ndarray
    left: np.ndarray
    right: np.ndarray

    def heights(self, distance: np.ndarray, track: int) -> np.ndarray:
        """Heights at ``distance`` on ``track``."""
        return np.interp(distance, self.distance, self.right if track else self.left)


def iso8608_psd(spatial_frequency: np.ndarray, road_class: str) -> np.ndarray:
    """Displacement PSD Gd(n) (m^3) of an ISO 8608 class, n in cycles/m."""
    return ISO8608_GD0[road_class] * (spatial_frequency / ISO8608_N0) ** -ISO8608_WAVINESS


def iso8608_track(length: float, road_class: str, rng: np.random.Generator,
                  spacing: float = RANDOM_ROAD_SPACING) -> np.ndarray:
    """One random track of ``length`` m sampled every ``spacing`` m.

    A sum of harmonics with the class's PSD in the ISO 8608 band and uniform
    random phases (an inverse real FFT); the period is the whole length.
    """
    count = int(math.ceil(length / spacing)) + 1
    frequencies = np.fft.rfftfreq(count, d=spacing)
    resolution = 1.0 / (count * spacing)
    band = (frequencies >= ISO8608_BAND[0]) & (frequencies <= ISO8608_BAND[1])
    amplitude = np.zeros_like(frequencies)
    amplitude[band] = np.sqrt(2.0 * iso8608_psd(frequencies[band], road_class) * resolution)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=frequencies.size)
    return np.fft.irfft(0.5 * count * amplitude * np.exp(1j * phases), n=count)


def random_road(length: float, road_class: str, seed: int, correlated: bool) -> TabulatedRoad:
    """An ISO 8608 road of ``length`` m: independent tracks unless ``correlated``."""
    left_rng, right_rng = (np.random.default_rng(s)
                           for s in np.random.SeedSequence(seed).spawn(2))
    left = iso8608_track(length, road_class, left_rng)
    right = left if correlated else iso8608_track(length, road_class, right_rng)
    distance = np.arange(left.size) * RANDOM_ROAD_SPACING
    fade = np.clip(distance / RANDOM_ROAD_FADE_IN, 0.0, 1.0)
    window = 0.5 * (1.0 - np.cos(np.pi * fade))
    return TabulatedRoad(distance, left * window, right * window)


def read_profile_csv(path: str | Path) -> TabulatedRoad:
    """Read a CSV of distance (m), left height (m) and optional right height (m).

    A header line and lines starting with ``#`` are skipped.  Distances must
    increase strictly and every value must be finite.
    """
    rows: list[list[float]] = []
    try:
        with open(path, newline='') as handle:
            for number, fields in enumerate(csv.reader(handle), start=1):
                if not fields or fields[0].lstrip().startswith('#'):
                    continue
                try:
                    values = [float(f) for f in fields if f.strip()]
                except ValueError:
                    if rows:
                        raise ValueError(f'{path}:{number}: not a number: {fields}') from None
                    continue
                if len(values) not in (2, 3):
                    raise ValueError(f'{path}:{number}: expected distance,left[,right], '
                                     f'got {len(values)} values')
                rows.append(values if len(values) == 3 else values + values[1:])
    except FileNotFoundError:
        raise ValueError(f'profile_file {str(path)!r} does not exist') from None
    table = np.array(rows, dtype=float)
    if table.shape[0] < 2:
        raise ValueError(f'profile_file {str(path)!r} needs at least two rows')
    if not np.all(np.isfinite(table)):
        raise ValueError(f'profile_file {str(path)!r} holds a NaN or infinite value')
    if np.any(np.diff(table[:, 0]) <= 0.0):
        raise ValueError(f'profile_file {str(path)!r}: distances must increase strictly')
    return TabulatedRoad(table[:, 0], table[:, 1], table[:, 2])


def corner_heights(profile: RoadProfile, front_distance: np.ndarray,
                   wheelbase: float) -> np.ndarray:
    """Road heights (n, 4) under front_left, front_right, rear_left, rear_right."""
    rear_distance = front_distance - wheelbase
    return np.column_stack((profile.heights(front_distance, 0),
                            profile.heights(front_distance, 1),
                            profile.heights(rear_distance, 0),
                            profile.heights(rear_distance, 1)))
