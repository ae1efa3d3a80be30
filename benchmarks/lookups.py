"""Cost of the compiled table look-ups, as the plant kernel will call them.

    python benchmarks/lookups.py

Prints JSON: nanoseconds per look-up for a 1-D curve, a 2-D torque map and a 3-D motor map of
the embedded parallel set (clamped, with the outside flag), compile time excluded and reported.
Reference (this machine, 2026-12): about 5 ns (1-D), 11 ns (2-D), 20-35 ns (3-D) per look-up.
"""
import json
import time

import numpy as np
from numba import njit

from hdhils.maps import CLAMP, interp1, interp2, interp3
from hdhils.params import reference


@njit  # not cached: numba's cache does not notice changes in the look-ups it inlines
def _loop(rev, max_trq, rev_acc, tq_axis, tq_map, m_speed, m_ref, m_vol, m_map, n):
    acc = 0.0
    outside = 0
    for k in range(n):
        s = 4000.0 * (k % 1000) / 1000.0
        a, o1 = interp1(rev, max_trq, s, CLAMP)
        b, o2 = interp2(rev_acc, tq_axis, tq_map, s, 55.0, CLAMP)
        c, o3 = interp3(m_speed, m_ref, m_vol, m_map, 2.0 * s, 55.0, 300.0, CLAMP)
        acc += a + b + c
        outside += o1 + o2 + o3
    return acc, outside


def main(n=3_000_000):
    ps = reference("parallel")
    args = (ps["eg_rev"], ps["eg_max_trq"], ps["eg_rev_acc"], ps["eg_tq"], ps["eg_tq_map"],
            ps["motor_speed"], ps["motor_ref"], ps["motor_vol"], ps["motor_tq_drive"])
    args = tuple(np.ascontiguousarray(a) for a in args)
    t0 = time.perf_counter()
    _loop(*args, 10)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    _loop(*args, n)
    wall = time.perf_counter() - t0
    print(json.dumps({"lookups": 3 * n, "wall_s": round(wall, 4), "ns_per_lookup": round(wall / (3 * n) * 1e9, 2),
                      "compile_s": round(compile_s, 3)}))


if __name__ == "__main__":
    main()
