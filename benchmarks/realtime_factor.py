"""Real-time factor of a model in closed loop (plant + reference ECU + driver) on JE05.

    python benchmarks/realtime_factor.py [--model parallel|series]

Runs the 1829 s of JE05 at the 0.5 ms step of the reference set, logging at 10 Hz, and prints
JSON {"steps", "wall_s", "realtime_factor", "compile_s"}: compile_s is the time of a first
short run (compiling, or loading the compiled cache), excluded from the factor. The target of
the model issues is >= 3000x on one core of this machine.

Measured here (2 cores, 2026-12-14; the machine's timings vary by up to 30 % between runs, so take
the best of several): parallel 2400-2600x, series 2300-2500x (about 440x and 410x before the loops
were compiled without numba's reference counting, hdhils.kernel).
"""
import argparse
import json
import time

from hdhils.cycles import load_cycle
from hdhils.params import reference
from hdhils.sim import simulator
from warm_up import warm_up_s


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", choices=["parallel", "series"], default="parallel")
    model = parser.parse_args().model
    simulate = simulator(model)
    ps = reference(model)
    cycle = load_cycle("je05")
    compile_s = warm_up_s(simulate, ps)
    t0 = time.perf_counter()
    run = simulate(ps, cycle.time_s, cycle.speed_kmh)
    wall = time.perf_counter() - t0
    steps = int(round(cycle.duration_s / ps["stepsize"]))
    print(json.dumps({"model": model, "steps": steps, "wall_s": round(wall, 3), "realtime_factor": round(cycle.duration_s / wall, 1),
                      "compile_s": round(compile_s, 3), "distance_km": round(float(run.channels["Distance"][-1]), 3)}))


if __name__ == "__main__":
    main()
