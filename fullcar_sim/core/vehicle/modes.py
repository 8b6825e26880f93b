"""The linear model's modes: natural frequency, damping ratio and a name.

Each eigenvalue ``lambda`` of the vertical model's ``A`` (every tire on the
road) gives an undamped natural frequency ``|lambda| / 2 pi`` (Hz) and a
damping ratio ``-Re lambda / |lambda|``.  A mode is named by the group of
coordinates that holds most of its kinetic energy, ``m_j |phi_j|^2`` of its
mode shape ``phi``.  The wheels of an axle are grouped in phase (hop) and
in anti-phase (tramp), and so are its motor bodies; left and right masses
are equal, so the two shares split the axle's energy exactly.  A real
eigenvalue is an overdamped motion: its "frequency" is a decay rate, and the
name says so.  No ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.run_config import RunConfig
from .model import WHEEL_Q, Vehicle, vehicle_from_config

#: Eigenvalues with an imaginary part below this (rad/s) are real: an overdamped mode.
_REAL = 1e-9


@dataclass(frozen=True)
class Mode:
    """One mode: ``name``, frequency (Hz), damping ratio and energy shares by group."""

    name: str
    frequency: float
    damping_ratio: float
    shares: dict[str, float]


def _groups(vehicle: Vehicle) -> dict[str, np.ndarray]:
    """Each group's rows of the orthonormal change of coordinates ``q -> groups``
    (in mass-scaled coordinates, so that squared norms are kinetic energies)."""
    layout = vehicle.layout
    n_q = layout.n_q
    unit = np.eye(n_q)
    root = np.sqrt(0.5)
    groups = {'body heave': unit[[0]], 'body roll': unit[[1]], 'body pitch': unit[[2]]}
    for axle, (left, right) in (('front', (0, 1)), ('rear', (2, 3))):
        groups[f'{axle} wheel hop'] = root * (unit[[WHEEL_Q + left]] + unit[[WHEEL_Q + right]])
        groups[f'{axle} wheel tramp'] = root * (unit[[WHEEL_Q + left]] - unit[[WHEEL_Q + right]])
        if left in layout.motors:
            motors = [layout.motor_coordinate(left)], [layout.motor_coordinate(right)]
            groups[f'{axle} motor in phase'] = root * (unit[motors[0]] + unit[motors[1]])
            groups[f'{axle} motor anti-phase'] = root * (unit[motors[0]] - unit[motors[1]])
    return groups


def vehicle_modes(vehicle: Vehicle) -> list[Mode]:
    """The modes of ``vehicle``, by ascending frequency."""
    a, _, _, _ = vehicle.state_space()
    n_q = vehicle.layout.n_q
    values, vectors = np.linalg.eig(a)
    mass_root = np.sqrt(np.diag(vehicle.mass_matrix()))
    groups = _groups(vehicle)
    modes = []
    for value, vector in zip(values, vectors.T, strict=True):
        if value.imag < -_REAL:
            continue  # the conjugate of a mode already counted
        energy = {name: float(np.sum(np.abs(rows @ (mass_root * vector[:n_q])) ** 2))
                  for name, rows in groups.items()}
        total = sum(energy.values())
        shares = {name: e / total for name, e in sorted(energy.items(), key=lambda i: -i[1])}
        size = abs(value)
        name = next(iter(shares)) + (' (overdamped)' if abs(value.imag) <= _REAL else '')
        ratio = float(-value.real / size)
        modes.append(Mode(name, float(size / (2.0 * np.pi)),
                          0.0 if abs(ratio) < 1e-12 else ratio, shares))
    return sorted(modes, key=lambda m: m.frequency)


def modes(config: RunConfig) -> list[Mode]:
    """The modes of a run's car, by ascending frequency."""
    return vehicle_modes(vehicle_from_config(config))


def modes_table(found: list[Mode], shown: int = 3) -> str:
    """A Markdown table of ``found``: name, frequency, damping ratio and the
    ``shown`` largest energy shares."""
    lines = ['| mode | frequency (Hz) | damping ratio | energy shares |', '|---|---|---|---|']
    for mode in found:
        shares = ', '.join(f'{name} {100 * share:.0f} %'
                           for name, share in list(mode.shares.items())[:shown] if share >= 0.005)
        lines.append(f'| {mode.name} | {mode.frequency:.3f} | {mode.damping_ratio:.3f} '
                     f'| {shares} |')
    return '\n'.join(lines)
