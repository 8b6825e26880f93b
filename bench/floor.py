"""The machine's floor beside a real-time run, in a process of its own.

``python bench/floor.py OUT.json SECONDS`` runs :func:`run.machine_floor`'s
bare 10 ms sleeping loop for SECONDS and writes its period error (ms), so
that the bench judges a run against the floor of the same minute.
"""

from __future__ import annotations

import json
import sys

from run import machine_floor


def main() -> int:
    output, seconds = sys.argv[1], float(sys.argv[2])
    with open(output, 'w') as stream:
        json.dump(machine_floor(seconds, kinds=('sleep',))['sleep'], stream)
    return 0


if __name__ == '__main__':
    sys.exit(main())
