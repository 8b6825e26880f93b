"""Output files that are either complete or absent.

Every file is written to a temporary name in the target directory, flushed to
disk, then renamed over the target: a reader, or a run stopped half-way,
never sees a half-written file.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import signal
import sys
import tempfile
import threading
from pathlib import Path
from typing import IO, Any, Iterable, Iterator, Mapping, Sequence, Union

PathLike = Union[str, Path]


@contextlib.contextmanager
def atomic_stream(path: PathLike, mode: str = 'wb') -> Iterator[IO[Any]]:
    """A stream whose content appears at ``path`` only when the block ends
    without an exception, for a file written bit by bit (a sweep's rows)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp',
                                         dir=path.parent)
    try:
        with os.fdopen(handle, mode, **({} if 'b' in mode else {'newline': ''})) as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[None]:
    """Hold a Ctrl-C that arrives inside the block until its end, so that a set
    of files written together is all old or all new.  Only the main thread
    receives signals; elsewhere the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def atomic_write_bytes(path: PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, creating its directory."""
    with atomic_stream(path) as stream:
        stream.write(data)
    return Path(path)


def atomic_write_text(path: PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode())


def json_safe(value: Any) -> Any:
    """Replace non-finite floats (which JSON cannot hold) by None, recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def atomic_write_json(path: PathLike, value: Any) -> Path:
    """Write ``value`` as indented, strict JSON (inf and NaN become null)."""
    return atomic_write_text(path, json.dumps(json_safe(value), indent=2, allow_nan=False)
                             + '\n')


def atomic_write_csv(path: PathLike, header: Sequence[str],
                     rows: Iterable[Sequence[Any]]) -> Path:
    """Write a CSV file atomically."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator='\n')
    writer.writerow(header)
    writer.writerows(rows)
    return atomic_write_text(path, buffer.getvalue())


def save_figure(figure: Any, path: PathLike, dpi: int = 110, tight: bool = True) -> Path:
    """Lay out (unless ``tight`` is false) and render a matplotlib figure as a PNG,
    write it atomically, and close the figure."""
    import matplotlib.pyplot as plt
    if tight:
        figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format='png', dpi=dpi)
    plt.close(figure)
    return atomic_write_bytes(path, buffer.getvalue())


class ProgressBar:
    """A one-line progress indication on stderr, for runs that take a while."""

    def __init__(self, label: str, stream: Any = None) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self._shown = -1

    def __call__(self, fraction: float) -> None:
        """Show ``fraction`` (0..1) done; redraws only on a new percent."""
        percent = int(100 * min(max(fraction, 0.0), 1.0))
        if percent == self._shown:
            return
        self._shown = percent
        bar = '#' * (percent // 5)
        end = '\n' if percent == 100 else ''
        self.stream.write(f'\r{self.label:<32} [{bar:<20}] {percent:3d}%{end}')
        self.stream.flush()
