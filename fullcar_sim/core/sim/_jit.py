"""Optional numba compilation of the integrator's inner loop.

The kernels in :mod:`fullcar_sim.core.sim.kernel` are written in the subset of Python
that numba compiles.  Where numba is not installed (a ROS install without
``python3-numba``) the very same functions run as plain Python: the results
are the same, only slower.

Compiled, they follow numpy's error model: a division by zero would give an
infinity or NaN, which the integrator refuses as a divergence, instead of
raising.  Python's model costs a check on every division, and made
:func:`fullcar_sim.core.sim.kernel.nonlinear_forces` about four times slower.

The compiled kernels are cached on disk, keyed on more than numba keys them
on.  numba compiles the value of every global a kernel reads into its code as
a constant (``p[P_MU]`` reads a fixed offset), but its cache checks only the
kernel's own source file and bytecode: an offset changed in
:mod:`fullcar_sim.core.vehicle.model`, where the packed layout and the state's
slots are, would load a kernel compiled for the old one.  So each kernel's
cache key also holds :func:`constants_digest` of its module's globals, which
are the imported offsets among them: another layout compiles anew, and each
layout keeps its own entry.
"""

from __future__ import annotations

import enum
import hashlib
from types import ModuleType
from typing import Any, Callable, Mapping, Optional

import numpy as np

_numba: Optional[ModuleType]
try:
    import numba as _numba
    from numba.core.caching import FunctionCache as _FunctionCache
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

#: True when the kernels are compiled.
COMPILED = _numba is not None

#: Globals that numba compiles into a kernel as constants, besides arrays and
#: tuples of them.
_CONSTANT_TYPES = (bool, int, float, complex, str, bytes, type(None), enum.Enum, np.generic)


def _constant_text(value: Any) -> Optional[str]:
    """``value`` as numba would compile it in as a constant, in text; None for
    a global it calls or looks into instead (a module, a function, a kernel)."""
    if isinstance(value, _CONSTANT_TYPES):
        return repr(value)
    if isinstance(value, np.ndarray):
        data = hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()
        return f'array({value.dtype.str}, {value.shape}, {data})'
    if isinstance(value, tuple):
        items = [_constant_text(item) for item in value]
        known = [item for item in items if item is not None]
        return f'({", ".join(known)})' if len(known) == len(items) else None
    return None


def constants_digest(namespace: Mapping[str, Any]) -> str:
    """A digest (hex) of the values of the constants among a module's globals
    ``namespace``: those that numba compiles into the module's kernels."""
    lines = sorted(f'{name}={text}' for name, value in namespace.items()
                   if not name.startswith('__')
                   and (text := _constant_text(value)) is not None)
    return hashlib.sha256('\n'.join(lines).encode()).hexdigest()


if _numba is not None:
    class _ConstantsKeyedCache(_FunctionCache):
        """numba's on-disk cache of one kernel, whose index key (signature,
        target, bytecode) also holds the digest of its module's constants.

        A kernel compiled into another kernel is keyed with its caller: the
        kernels are all in one module, whose constants both share.
        """

        def _index_key(self, sig: Any, codegen: Any) -> tuple:
            return (*super()._index_key(sig, codegen),
                    constants_digest(self._py_func.__globals__))


def _cached(dispatcher: Any) -> Any:
    """``dispatcher`` with the cache that ``cache=True`` would give it, keyed on
    its module's constants too."""
    dispatcher._cache = _ConstantsKeyedCache(dispatcher.py_func)
    return dispatcher


def njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Compile ``function`` with numba (cached on disk), or return it as is."""
    if _numba is None:  # pragma: no cover
        return function
    return _cached(_numba.njit(fastmath=False, error_model='numpy')(function))


def inline_njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Like :func:`njit`, inlined into its callers.

    For a small helper of a hot loop that takes many arrays: passing them
    costs more than the helper's own work.
    """
    if _numba is None:  # pragma: no cover
        return function
    return _cached(_numba.njit(fastmath=False, error_model='numpy', inline='always')(function))


def dot_njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Like :func:`njit`, for small dot products that may be summed in any order.

    Only reassociation and fused multiply-adds are allowed, so that the
    sums vectorise; NaN and infinity keep their meaning, which the divergence
    check relies on.
    """
    if _numba is None:  # pragma: no cover
        return function
    return _cached(_numba.njit(fastmath={'reassoc', 'contract'},
                               error_model='numpy')(function))


def parallel_njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Like :func:`njit`, with ``numba.prange`` loops run on all cores."""
    if _numba is None:  # pragma: no cover
        return function
    return _cached(_numba.njit(parallel=True, fastmath=False, error_model='numpy')(function))


#: ``numba.prange`` when compiled (its loops share the cores), ``range`` otherwise.
prange = range if _numba is None else _numba.prange


def set_threads(count: int) -> None:
    """Run the ``prange`` loops on at most ``count`` threads (no-op uncompiled)."""
    if _numba is not None:
        # numba sets its config from the environment at import, out of a checker's sight.
        most = _numba.config.NUMBA_NUM_THREADS
        _numba.set_num_threads(max(1, min(int(count), most)))
