"""The machine's floor beside a real-time run, in a process of its own.

``python bench/floor.py OUT.npz SECONDS`` runs :func:`run.floor_wakes`'s bare
10 ms sleeping loop for SECONDS and writes its wake-up instants (monotonic s,
``wakes``), so that the bench judges a run against the floor of the same
minute, and can tell whether a long interval of the run was a stall of the
whole machine.
"""

from __future__ import annotations

import sys

import numpy as np
from run import floor_wakes


def main() -> int:
    output, seconds = sys.argv[1], float(sys.argv[2])
    np.savez(output, wakes=floor_wakes(seconds))
    return 0


if __name__ == '__main__':
    sys.exit(main())
