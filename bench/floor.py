"""The machine's floor: a bare loop's wake-ups, beside a real-time run or alone.

``python -m bench.floor OUT.npz SECONDS`` runs :func:`floor_wakes`'s bare
10 ms sleeping loop for SECONDS in a process of its own and writes its
wake-up instants (monotonic s, ``wakes``), so that the bench judges a run
against the floor of the same minute, and can tell whether a long interval of
the run was a stall of the whole machine.  :func:`machine_floor` is the
bench's own row of it.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from fullcar_sim.core.runtime.timing import period_errors_ms


def floor_wakes(seconds: float, period: float = 0.01, kind: str = 'sleep') -> np.ndarray:
    """The wake-up instants (monotonic s) of a bare loop that waits for
    deadlines ``period`` apart for ``seconds``, sleeping or spinning (``kind``)."""
    def wait_sleeping(deadline: float) -> None:
        time.sleep(max(0.0, deadline - time.monotonic()))

    def wait_spinning(deadline: float) -> None:
        while time.monotonic() < deadline:
            pass

    wait = {'sleep': wait_sleeping, 'spin': wait_spinning}[kind]
    wakes = []
    deadline = time.monotonic()
    end = deadline + seconds
    while deadline < end:
        deadline += period
        wait(deadline)
        wakes.append(time.monotonic())
    return np.array(wakes)


def machine_floor(seconds: float, period: float = 0.01,
                  kinds: tuple[str, ...] = ('sleep', 'spin')) -> dict[str, dict[str, float]]:
    """The machine's own floor under a real-time period error (ms).

    A bare loop waits for deadlines ``period`` apart, and its wake-ups are
    scored like the simulator's publishes: ``|wake-up interval - period|``,
    p50, p99 and max.  ``sleep`` waits as the simulator's timer does;
    ``spin`` polls the clock without ever yielding the core, so what it
    shows is time the process was not running at all, which no timer or
    sleep can avoid.  Each of ``kinds`` runs for its share of ``seconds``.
    """
    return {kind: period_errors_ms(floor_wakes(seconds / len(kinds), period, kind), period)
            for kind in kinds}


def main() -> int:
    """Run the sleeping loop for SECONDS and write its wake-ups to OUT.npz."""
    output, seconds = sys.argv[1], float(sys.argv[2])
    np.savez(output, wakes=floor_wakes(seconds))
    return 0


if __name__ == '__main__':
    sys.exit(main())
