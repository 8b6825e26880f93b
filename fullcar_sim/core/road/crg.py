"""OpenCRG road surfaces in and out, through pycrg (ASAM's OpenCRG C API).

Reading (``profile: crg``, ``profile_file: road.crg``).  The road's distance 0
is the file's first cross section (u = u_start), and the car drives along its
reference line.  Each wheel's height is OpenCRG's own evaluation
(``uv_to_z``) at its lateral position: v = +track_width/2 for the left
wheels and -track_width/2 for the right ones (v positive to the left, as
OpenCRG has it), both shifted by ``crg_lateral_offset``.  A wheel before the
first cross section (the rear wheels at the start) gets the first cross
section's height, the edge height, as OpenCRG's evaluator keeps it.  A run
that would take a wheel past the last cross section, or a lateral position
off the surface, is refused before it starts.

Writing (``fullcar-sim road-export``): the left and right tracks of any of the
package's roads as two long sections at the wheels' lateral positions, in
double precision (KDBI), every :data:`~fullcar_sim.core.road.profiles.RANDOM_ROAD_SPACING`
m from u = 0, written by pycrg's own writer.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .profiles import RANDOM_ROAD_SPACING, RoadProfile, TabulatedRoad


def _pycrg() -> Any:
    try:
        import pycrg
    except ImportError as error:
        raise ValueError(f"profile='crg' needs pycrg ({error}): pip install "
                         "'fullcar_sim[crg]'") from None
    return pycrg


class CrgRoad:
    """An OpenCRG file as a road: the heights at the left and right wheels' lateral
    positions ``lateral`` (m, v of the left then the right wheels)."""

    def __init__(self, path: str | Path, lateral: tuple[float, float]) -> None:
        self.path = str(path)
        self.lateral = (float(lateral[0]), float(lateral[1]))
        self._surface: Optional[Any] = None
        surface = self._open()
        self.u_start, self.u_end = (float(u) for u in surface.u_range())
        v_low, v_high = (float(v) for v in surface.v_range())
        outside = [v for v in self.lateral if not v_low <= v <= v_high]
        if outside:
            raise ValueError(f'profile_file {self.path!r}: a wheel at v={outside[0]:g} m is off '
                             f'the surface, which spans v from {v_low:g} to {v_high:g} m '
                             '(choose crg_lateral_offset within it)')

    @property
    def length(self) -> float:
        """The distance (m) from the first cross section to the last."""
        return self.u_end - self.u_start

    def _open(self) -> Any:
        if self._surface is None:
            pycrg = _pycrg()
            if not Path(self.path).is_file():
                raise ValueError(f'profile_file {self.path!r} does not exist')
            try:
                self._surface = pycrg.RoadSurface.open(self.path)
            except pycrg.OpenCRGError as error:
                raise ValueError(f'profile_file {self.path!r} is not a readable OpenCRG file: '
                                 f'{" ".join(str(error).split())}') from None
        return self._surface

    def __getstate__(self) -> dict[str, Any]:
        # The library's handle stays in its process: a copy opens the file again.
        return {'path': self.path, 'lateral': self.lateral, 'u_start': self.u_start,
                'u_end': self.u_end, '_surface': None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def heights(self, distance: np.ndarray, track: int) -> np.ndarray:
        """Heights at ``distance`` (m from the first cross section) on ``track``."""
        u = self.u_start + np.maximum(np.asarray(distance, dtype=float), 0.0)
        v = np.full(u.shape, self.lateral[track])
        return np.asarray(self._open().contact_point.uv_to_z_many(u, v), dtype=float)


def read_crg(path: str | Path, track_width: float, lateral_offset: float = 0.0) -> CrgRoad:
    """The OpenCRG file ``path`` as a road for a car of ``track_width`` (m)."""
    half = 0.5 * float(track_width)
    return CrgRoad(path, (half + lateral_offset, -half + lateral_offset))


def road_grid(profile: RoadProfile, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Distances (m) every RANDOM_ROAD_SPACING from 0 to at least ``length``, and the
    heights (n, 2) of the left and right tracks there.  A tabulated road keeps
    its own grid."""
    if isinstance(profile, TabulatedRoad):
        distance = profile.distance
    else:
        distance = np.arange(int(np.ceil(length / RANDOM_ROAD_SPACING)) + 1) * RANDOM_ROAD_SPACING
    return distance, np.column_stack((profile.heights(distance, 0), profile.heights(distance, 1)))


def write_crg(path: str | Path, profile: RoadProfile, length: float, track_width: float,
              comment: str = '') -> Path:
    """Write ``profile`` up to ``length`` m as an OpenCRG file (see the module)."""
    pycrg = _pycrg()
    distance, heights = road_grid(profile, length)
    spacing = float(distance[1] - distance[0])
    if not np.allclose(np.diff(distance), spacing, rtol=0.0, atol=1e-9):
        raise ValueError('an OpenCRG file needs equidistant cross sections; this road is '
                         'tabulated at uneven distances')
    half = 0.5 * float(track_width)
    path = Path(path)
    partial = path.with_name(path.name + '.partial')
    # The right track has the lower v: the columns go from right to left.  Written
    # beside the target and renamed, so no half-written file is ever left there.
    try:
        pycrg.write(partial, heights[:, ::-1], spacing, np.array([-half, half]), u0=0.0,
                    fmt='KDBI', comment=comment or 'fullcar_sim road')
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path
