"""JE05 with the ECU or the plant as an FMU: hdhils's reference ECU (``--part ecu``) or HEV model
(``--part plant``) exported with pythonfmu and run through FMPy in place of its own, 10 ms
communication steps (docs/fmi.md).

    python benchmarks/fmu.py [--seconds 1829] [--model parallel|series] [--part ecu|plant]

Prints the frames, the wall time of the run (the compile cache warm: a short untimed run first),
frames per second, the cost per frame (FMPy's setReal / doStep / getReal, the ECU's Python and
the model's 20 steps), and the run's figures beside the same ECU outside the model at the same
frame (the plant: its speed's r2 and the fuel's difference, the driver model once a frame outside
the FMU). Target of the FMU issue on two cores: the whole of JE05 (182 900 frames) in <= 60 s.
"""
import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from hdhils.cycles import load_cycle
from hdhils.fmi.ecu import FmuEcu, fmu_description, load_binding
from hdhils.fmi.export import export_ecu_fmu, export_plant_fmu
from hdhils.fmi.plant import PlantFmuSimulate
from hdhils.hil.emulator import reference_ecu
from hdhils.hil.loop import with_firing
from hdhils.params import reference
from hdhils.sim import simulator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1829.0)
    parser.add_argument("--model", choices=["parallel", "series"], default="parallel")
    parser.add_argument("--part", choices=["ecu", "plant"], default="ecu")
    args = parser.parse_args()
    ps, je05 = reference(args.model), load_cycle("je05")
    keep = je05.time_s <= args.seconds
    t, v = je05.time_s[keep], je05.speed_kmh[keep]
    simulate = simulator(args.model)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{args.part}.fmu"
        path.write_bytes((export_ecu_fmu if args.part == "ecu" else export_plant_fmu)(ps, path))
        md = fmu_description(path)

        def run(seconds):
            n = t <= t[0] + seconds
            if args.part == "plant":
                t0 = time.perf_counter()
                result = PlantFmuSimulate(path, None, 0.01)(ps, t[n], v[n])
                return result, time.perf_counter() - t0, int(round((t[n][-1] - t[0]) / 0.01))
            side = FmuEcu(path, load_binding(None, args.model, md, path), md, frame_s=0.01)
            try:
                t0 = time.perf_counter()
                result = simulate(ps, t[n], v[n], external_ecu=side, frame_s=0.01)
                return result, time.perf_counter() - t0, side.frames
            finally:
                side.close()

        run(2.0)  # warm: the compiled loop and the FMU's first import
        result, wall, frames = run(args.seconds)
    ecu = reference_ecu(ps, 0.01)
    native = simulate(ps, t, v, external_ecu=lambda time_s, values: with_firing(ecu.step(values)), frame_s=0.01)
    speed = "Speed_Out" if args.model == "parallel" else "Vehicle_Speed"
    a, b = result.channels[speed], native.channels[speed]
    print(json.dumps({"model": args.model, "part": args.part, "frames": frames, "wall_s": round(wall, 2),
                      "frames_per_s": round(frames / wall), "us_per_frame": round(wall / frames * 1e6, 1),
                      "fuel_l": round(result.fuel_l, 5), "native_fuel_l": round(native.fuel_l, 5),
                      "fuel_difference_pct": round((result.fuel_l / native.fuel_l - 1.0) * 100.0, 3),
                      "speed_r2_to_native": float(np.corrcoef(a, b)[0, 1] ** 2),
                      "speed_equal_to_native": bool(np.array_equal(a, b))}, indent=1))
    import os

    os._exit(0)  # a pythonfmu FMU's library in this interpreter: no teardown (docs/fmi.md)


if __name__ == "__main__":
    main()
