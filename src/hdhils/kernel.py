"""The decorator of the simulation loops (the functions that step a plant many times).

numba reference-counts every array it hands to a function, inlined ones included (an atomic
increment and decrement, each a call into its runtime), and its pruning pass cannot remove the
pairs around the branches that check a call for an exception. The plant reads a dozen tables per
0.5 ms step, so those calls were most of its time: the parallel plant's step took 556 ns with
them and 113 ns without (same numbers to the last bit; benchmarks/plant_step.py).

``kernel`` compiles a loop without numba's runtime (the ``_nrt=False`` option, long-standing
though not documented; numba issues #1204, #2345, #2350). The price: a kernel cannot allocate an
array (numba refuses to compile ``np.empty`` in it), so its buffers are passed in. The arrays it
reads belong to the caller, which holds them for the whole call.

The functions a kernel calls are ``inlined``: compiled on their own and marked for LLVM to inline
(numba's ``forceinline``, LLVM's ``alwaysinline``). They were inlined at numba's IR level before
(``inline="always"``), which copies and re-analyses a callee's IR at every call site, nested ones
included: the parallel closed loop took 96 s to compile that way and 32 s this way, and runs as
fast (benchmarks/cold_start.py, benchmarks/realtime_factor.py). A plain call (neither) keeps the
function apart and passes its records as hundreds of flattened arguments: 3 to 6 times slower.

A kernel is compiled once for each combination of its arguments' types (numba's specialisations):
:func:`record` gives every set the same types, so that a vehicle whose maps differ only in size
or values reuses the compiled kernel.
"""
import numpy as np
from numba import njit

from hdhils import _numba_cache

# before the first decorator below: every compiled function of the package is made through this
# module (hdhils.maps imports it first), so the content-keyed cache serves them all, and a command
# that compiles nothing does not import numba at all
_numba_cache.configure()

# error_model "numpy": a float division by zero gives Inf or NaN, which the plants' state checks stop
# at with the time and the component, instead of numba's test of every divisor (~1.5 % of a step)
kernel = njit(cache=True, _nrt=False, error_model="numpy")
inlined = njit(cache=True, _nrt=False, error_model="numpy", forceinline=True)


def record(cls, *values, **named):
    """The kernel-ready NamedTuple ``cls(*values, **named)``, each field in the one type its
    annotation names: ``float``, ``int`` and ``bool`` as Python scalars, arrays as C-contiguous,
    writable float64 copies (a parameter set's arrays are read-only, a derived array is not: to
    numba these are two types, and each mix a kernel of its own)."""
    built = cls(*values, **named)
    return cls(*(_kernel_value(value, kind) for value, kind in zip(built, cls.__annotations__.values())))


_SCALARS = {"float": float, "int": int, "bool": bool}


def _kernel_value(value, kind):
    kind = getattr(kind, "__forward_arg__", kind)  # NamedTuple holds a postponed annotation as a ForwardRef
    if kind in _SCALARS:
        return _SCALARS[kind](value)
    if kind == "np.ndarray":
        return np.array(value, dtype=np.float64, order="C")  # a copy: writable, whatever it came from
    return value  # a nested record, made by record() itself


@inlined
def ramp(u0, u1, j, w):
    """Input ``j`` a fraction ``w`` of the way from ``u0`` to ``u1``."""
    return u0[j] + w * (u1[j] - u0[j])


@inlined
def check_log_room(log, log_pos, n_steps, log_every):
    """A kernel writes its log rows unchecked (numba does not check bounds): refuse a log too short
    for the rows ``n_steps`` will write."""
    if log_pos + n_steps // log_every > log.shape[0]:
        raise ValueError("the log has no room for the rows of this advance")
