"""Optional numba compilation of the integrator's inner loop.

The kernels in :mod:`fullcar_sim.core.sim.kernel` are written in the subset of Python
that numba compiles.  Where numba is not installed (a ROS install without
``python3-numba``) the very same functions run as plain Python: the results
are the same, only slower.

Compiled, they follow numpy's error model: a division by zero would give an
infinity or NaN, which the integrator refuses as a divergence, instead of
raising.  Python's model costs a check on every division, and made
:func:`fullcar_sim.core.sim.kernel.nonlinear_forces` about four times slower.
"""

from __future__ import annotations

from typing import Any, Callable

try:
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

#: True when the kernels are compiled.
COMPILED = _numba is not None


def njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Compile ``function`` with numba (cached on disk), or return it as is."""
    if _numba is None:  # pragma: no cover
        return function
    return _numba.njit(cache=True, fastmath=False, error_model='numpy')(function)


def inline_njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Like :func:`njit`, inlined into its callers.

    For a small helper of a hot loop that takes many arrays: passing them
    costs more than the helper's own work.
    """
    if _numba is None:  # pragma: no cover
        return function
    return _numba.njit(cache=True, fastmath=False, error_model='numpy',
                       inline='always')(function)


def dot_njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Like :func:`njit`, for small dot products that may be summed in any order.

    Only reassociation and fused multiply-adds are allowed, so that the
    sums vectorise; NaN and infinity keep their meaning, which the divergence
    check relies on.
    """
    if _numba is None:  # pragma: no cover
        return function
    return _numba.njit(cache=True, fastmath={'reassoc', 'contract'},
                       error_model='numpy')(function)


def parallel_njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Like :func:`njit`, with ``numba.prange`` loops run on all cores."""
    if _numba is None:  # pragma: no cover
        return function
    return _numba.njit(cache=True, parallel=True, fastmath=False,
                       error_model='numpy')(function)


#: ``numba.prange`` when compiled (its loops share the cores), ``range`` otherwise.
prange = range if _numba is None else _numba.prange


def set_threads(count: int) -> None:
    """Run the ``prange`` loops on at most ``count`` threads (no-op uncompiled)."""
    if _numba is not None:
        _numba.set_num_threads(max(1, min(int(count), _numba.config.NUMBA_NUM_THREADS)))
