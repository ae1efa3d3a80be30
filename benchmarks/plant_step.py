"""Cost of one 0.5 ms step of the parallel plant kernel (no ECU or driver yet).

    python benchmarks/plant_step.py

Runs 1829 s (the length of JE05) of a drive on the engine in 4th gear with the motor assisting
and regenerating by turns (40 Nm / -40 Nm every 10 s, so that the SOC stays in range), chunked
in 0.1 s like the replay, and prints JSON {"steps", "wall_s", "realtime_factor", "ns_per_step",
"compile_s"}; compile (or cache load) time is excluded from the factor and reported. The target
of the open issue, >= 3000x with ECU and driver, needs about 160 ns per step.
Measured here (2 cores, 2026-12-14): about 105-145 ns per step, 3500x real time (550-610 ns
before the loops were compiled without numba's reference counting, hdhils.kernel). About 35 ns of
that is the call into the compiled loop for each 0.1 s chunk (~7 us); in 10 s chunks the same
steps take ~28 ns: with steady inputs the plant is a small part of the closed loop's ~185 ns.
"""
import json
import time

import numpy as np

from hdhils.params import reference
from hdhils.plant import parallel as P


def main(seconds=1829.0):
    plant = P.compile_parallel(reference("parallel"))
    p = plant.drive
    x = P.initial_state(plant, 60.0, 4.0)
    u = np.zeros(P.N_INPUT)
    u[[P.IN_ENGINE_TQ, P.IN_MOTOR_TQ, P.IN_SHIFT, P.IN_CLUTCH_PCT]] = 150.0, 40.0, 4.0, 100.0
    chunk = int(round(0.1 / p.dt))
    log = np.zeros((int(seconds / 0.1) + 2, P.N_OUTPUT))
    t0 = time.perf_counter()
    P.advance(plant, x.copy(), u, u, chunk, chunk, log, 0)
    compile_s = time.perf_counter() - t0
    n_chunks = int(round(seconds / 0.1))
    pos = 0
    t0 = time.perf_counter()
    for k in range(n_chunks):
        u[P.IN_BRAKE_N] = 0.0 if x[P.W_WHEEL] * p.rd < 20.0 else 6000.0  # keep the speed in a realistic range
        u[P.IN_MOTOR_TQ] = 40.0 if (k // 100) % 2 == 0 else -40.0
        pos, status, done = P.advance(plant, x, u, u, chunk, chunk, log, pos)
        P.check_status(status, (k * chunk + done) * p.dt)
    wall = time.perf_counter() - t0
    steps = n_chunks * chunk
    print(json.dumps({"steps": steps, "wall_s": round(wall, 3), "realtime_factor": round(seconds / wall, 1),
                      "ns_per_step": round(wall / steps * 1e9, 1), "compile_s": round(compile_s, 3)}))


if __name__ == "__main__":
    main()
