"""Real-time factor of a model in closed loop (plant + reference ECU + driver) on JE05.

    python benchmarks/realtime_factor.py [--model parallel|series] [--repeat 10]

Runs the 1829 s of JE05 at the 0.5 ms step of the reference set, logging at 10 Hz, ``--repeat``
times in one process, and prints JSON {"steps", "wall_s", "realtime_factor", "compile_s",
"median_realtime_factor"}: wall_s and realtime_factor are the best run's (the usual practice for
timings on a shared machine, whose single runs here vary by up to 40 %), compile_s the time of a
first short run (compiling, or loading the compiled cache), excluded from the factor. The target
of the model issues is >= 3000x on one core of this machine.

Measured here 2026-12-24 (session 17, issue 26), --repeat 15 alternated five times with the version
before issue 26 (f0533f9): parallel best 4857-5085x against 4373-4686x (the machine was fast that
hour), 6-11 % faster, since the motor's torque lag is 0 below the set's denormalNumber (1e-15, Ch.1's
parameter files): held at rest (issue 26 cause 3), the lag decayed into subnormal numbers in JE05's
stops, each operation on them a microcode assist (the 7 % below, and more); series best 4621-5286x
against 4471-4571x. The flush moves no check's or fuel-economy's figure (emission-cycle's W_eng_ref
+0.2 %: CHANGELOG).

Measured here 2026-12-24 (session 16, issue 26), --repeat 10 alternated with the version before it
on the same minutes (the machine's speed moved between 2000x and 3300x within minutes): parallel
best 2878-2957x against 3103-3270x, about 7 % slower: the reference ECU's motor levels (the maps'
torques at 65 % and 78 %, three tables read every step) and the driveline held at rest; with the
levels held constant the loop ran 3580-3660x.

Measured here (2 cores, 2026-12-15, --repeat 10, three runs): parallel best 3075-3144x, median
3025-3128x, series best 4500x, median 4469x since the motor's maps are read without their flat
voltage axis, the gear's index is kept and the ECU's fixed-throttle reads are precomputed
(docs/parallel_model_notes.md, session 7); 2026-12-14: parallel best 2806-2814x, median 2799-2808x (the
same run varies by 5 % from one minute to the next); series best 4152x, median 4145x with the driver
tuning of session 6 (3490x / 3456x in the same process with the one before: the closer driver leaves
the loop less work), 3442-3514x / 3350-3455x of session 5 since the generator's maps are skipped at no torque
(3061-3105x / 2984-3071x before; about 440x and 410x before the loops were compiled without
numba's reference counting, hdhils.kernel).
"""
import argparse
import json
import statistics
import time

from hdhils.cycles import load_cycle
from hdhils.params import reference
from hdhils.sim import simulator
from warm_up import warm_up_s


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", choices=["parallel", "series"], default="parallel")
    parser.add_argument("--repeat", type=int, default=5, help="runs of the cycle; the best is reported (default 5)")
    args = parser.parse_args()
    simulate = simulator(args.model)
    ps = reference(args.model)
    cycle = load_cycle("je05")
    compile_s = warm_up_s(simulate, ps)
    walls = []
    for _ in range(max(args.repeat, 1)):
        t0 = time.perf_counter()
        run = simulate(ps, cycle.time_s, cycle.speed_kmh)
        walls.append(time.perf_counter() - t0)
    wall, median = min(walls), statistics.median(walls)
    steps = int(round(cycle.duration_s / ps["stepsize"]))
    print(json.dumps({"model": args.model, "steps": steps, "wall_s": round(wall, 3),
                      "realtime_factor": round(cycle.duration_s / wall, 1), "compile_s": round(compile_s, 3),
                      "median_realtime_factor": round(cycle.duration_s / median, 1), "runs": len(walls),
                      "distance_km": round(float(run.channels["Distance"][-1]), 3)}))


if __name__ == "__main__":
    main()
