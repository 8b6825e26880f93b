"""Example test script: a heavier in-wheel motor raises the dynamic tire load.

Run it with the venv's Python, the nodes as separate processes:

    .venv/bin/python examples/heavier_motor_raises_tire_load.py

It exits 0 when the check holds and 1 otherwise, so it can serve as a test.
"""

import sys

from fullcar_sim.app.testing import run

ROAD = {'profile': 'iso8608', 'road_class': 'C', 'speed': 20.0, 'duration': 5.0,
        'real_time_factor': 0.0}


def dynamic_tire_load(motor_mass: float) -> float:
    """RMS dynamic load of the front tires (N) with ``motor_mass`` kg per wheel."""
    result = run({**ROAD, 'motor_mass': motor_mass})
    return result.metrics['metrics']['rms_dyn_tire_load_front']


def main() -> int:
    light, heavy = dynamic_tire_load(0.0), dynamic_tire_load(40.0)
    print(f'rms dynamic front tire load: {light:.1f} N without motor, {heavy:.1f} N with 40 kg')
    return 0 if heavy > light else 1


if __name__ == '__main__':
    sys.exit(main())
