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
"""
from numba import njit

# error_model "numpy": a float division by zero gives Inf or NaN, which the plants' state checks stop
# at with the time and the component, instead of numba's test of every divisor (~1.5 % of a step)
kernel = njit(cache=True, _nrt=False, error_model="numpy")


@njit(cache=True, inline="always")
def ramp(u0, u1, j, w):
    """Input ``j`` a fraction ``w`` of the way from ``u0`` to ``u1``."""
    return u0[j] + w * (u1[j] - u0[j])


@njit(cache=True, inline="always")
def check_log_room(log, log_pos, n_steps, log_every):
    """A kernel writes its log rows unchecked (numba does not check bounds): refuse a log too short
    for the rows ``n_steps`` will write."""
    if log_pos + n_steps // log_every > log.shape[0]:
        raise ValueError("the log has no room for the rows of this advance")
