"""Keeping the machine's cores quick to wake while a real-time run goes on.

On a virtual machine an idle core halts, and a halted virtual CPU is woken
by the host: a sleeping timer there can fire tens of ms late, in every
process at once (``doc/jitter.md``).  Linux's PM QoS interface,
``/dev/cpu_dma_latency``, bounds the wake-up latency that the cpuidle
governor may choose idle states for: at 0 an idle core polls instead of
halting.  The limit holds for the whole machine while the file stays open,
and ends when it is closed (or the process exits).  Writing it needs root or
a udev rule; ``tuned``'s latency-performance profile sets the same limit.
"""

from __future__ import annotations

import os
import struct
from typing import Optional

#: The kernel's PM QoS file for the CPU wake-up latency limit (us).
CPU_LATENCY_FILE = '/dev/cpu_dma_latency'


class CpuLatencyHold:
    """Holds the machine's CPU wake-up latency limit at ``limit_us`` until
    :meth:`release`; :attr:`problem` says why it could not, if it could not."""

    def __init__(self, limit_us: int, path: str = CPU_LATENCY_FILE) -> None:
        self.limit_us = limit_us
        self.path = path
        self.problem: Optional[str] = None
        self._fd: Optional[int] = None
        try:
            self._fd = os.open(path, os.O_WRONLY)
            os.write(self._fd, struct.pack('i', limit_us))
        except OSError as error:
            self.release()
            self.problem = (f'cpu_latency_limit={limit_us} us could not be held: {path}: '
                            f'{error.strerror} (it needs write access to {path}, e.g. root)')

    @property
    def held(self) -> bool:
        """Whether the limit is in force."""
        return self._fd is not None

    def release(self) -> None:
        """End the limit (the kernel drops it when the file closes)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def current_limit_us(path: str = CPU_LATENCY_FILE) -> Optional[int]:
    """The limit in force now (us), or None if the file cannot be read."""
    try:
        with open(path, 'rb') as stream:
            return struct.unpack('i', stream.read(4))[0]
    except OSError:
        return None
