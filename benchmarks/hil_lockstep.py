"""A lock-step HILS run against the reference ECU emulator over python-can's virtual bus, against
the SILS run of the same model (the equivalence of the HIL issue).

    python benchmarks/hil_lockstep.py [--model parallel|series] [--seconds 300] [--frame-ms 10]

Runs the model over the first ``--seconds`` of JE05 both ways and prints JSON: vehicle
speed and engine speed r² and largest difference, fuel difference, fail-release events, the frames
and the lock-step run's wall time and frames per second (the Python work per frame: the
interface's encode and decode, the bus, the emulator's step, one call into the compiled loop).

Measured here (2 cores, 2026-12-16), 300 s: vehicle speed r² 0.999999, |dv| 0.31 km/h, engine speed
r² 0.99989, fuel +0.03 %, no events; 30000 frames in 24.7 s, 1217 frames/s (0.82 ms of work per
10 ms frame: the lock-step loop runs 12x faster than real time). The whole of JE05 (``--seconds
1829``): vehicle speed r² 0.999999, |dv| 0.31 km/h, engine speed r² 0.99985, fuel +0.10 %, no
events, 182900 frames in 152 s (1202 frames/s, with a test suite running beside it). Series, the
whole of JE05 (2026-12-17, the taper at the motor's rotation limit): vehicle speed r² 1.0, |dv|
0.028 km/h, engine speed r² 0.99968, fuel +0.017 %, no events, 182900 frames in 77 s.
2026-12-22 (a million Python additions in 78 ms), the parallel model, the whole of JE05: 182900
frames in 31.0 s, 5903 frames/s (the interface's encode and decode planned once per message; the
same hour without that, 300 s: 5303 frames/s, with it 5814). 2026-12-24 (a million additions in 313 ms,
a test suite beside it), 120 s, with the gear pattern's fifth HILS frame: 1017 and 1404 frames/s,
without it (a8bdc1b, alternated) 1379 and 1549.
"""
import argparse
import json
import time

import numpy as np

from hdhils.cycles import load_cycle
from hdhils.hil.lockstep import run_lockstep
from hdhils.params import load
from hdhils.sim import simulator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", choices=["parallel", "series"], default="parallel")
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--frame-ms", type=float, default=10.0)
    args = parser.parse_args()
    ps = load(args.model)
    speed, engine = ("Speed_Out", "Ne_rpm_Out") if args.model == "parallel" else ("Vehicle_Speed", "Eng_Ne")
    je05 = load_cycle("je05")
    keep = je05.time_s <= args.seconds
    t, v = je05.time_s[keep], je05.speed_kmh[keep]
    sils = simulator(args.model)(ps, t, v)
    run_lockstep(ps, t[:3], v[:3], frame_s=args.frame_ms / 1000.0)  # compiles the emulator's functions
    t0 = time.perf_counter()
    result = run_lockstep(ps, t, v, frame_s=args.frame_ms / 1000.0)
    wall = time.perf_counter() - t0
    run = result.run
    r2 = lambda k: float(np.corrcoef(run.channels[k], sils.channels[k])[0, 1] ** 2)  # noqa: E731
    diff = lambda k: float(np.max(np.abs(run.channels[k] - sils.channels[k])))  # noqa: E731
    print(json.dumps({"seconds": float(t[-1] - t[0]), "frames": result.frames, "wall_s": round(wall, 2),
                      "frames_per_s": round(result.frames / wall), "speed_r2": round(r2(speed), 6),
                      "speed_max_diff_kmh": round(diff(speed), 3), "engine_speed_r2": round(r2(engine), 6),
                      "fuel_diff_pct": round(100 * (run.fuel_l / sils.fuel_l - 1), 3),
                      "events": [e.to_json() for e in result.state.events]}, indent=1))


if __name__ == "__main__":
    main()
