"""Time of the whole fuel consumption rate procedure (Ch.3 §3) on an embedded vehicle.

    python benchmarks/fuel_economy.py [--vehicle parallel|series]

Runs the three modes with their initial-SOC searches as ``hdhils fuel-economy`` does and prints
JSON {"wall_s", "runs", "simulated_s", "compile_s", "realtime_factor"}: compile_s is a first short
run (compiling, or loading the compiled cache), excluded. Target of the fuel-economy issue:
wall_s <= 10 once the kernel cache is warm.
"""
import argparse
import json
import time

from hdhils.params import reference
from hdhils.procedures.categories import category_spec
from hdhils.procedures.fuel_economy import DEFAULT_CATEGORY, default_transmission, fuel_economy
from hdhils.sim import simulator
from warm_up import warm_up_s


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--vehicle", choices=sorted(DEFAULT_CATEGORY), default="parallel")
    vehicle = parser.parse_args().vehicle
    ps = reference(vehicle)
    compile_s = warm_up_s(simulator(vehicle), ps)
    t0 = time.perf_counter()
    result = fuel_economy(ps, category_spec(DEFAULT_CATEGORY[vehicle]), default_transmission(vehicle))
    wall = time.perf_counter() - t0
    runs = sum(len(m.iterations) for m in result.modes.values())
    simulated = sum(len(m.iterations) * (m.run.time_s[-1] - m.run.time_s[0]) for m in result.modes.values())
    print(json.dumps({"vehicle": vehicle, "wall_s": round(wall, 2), "runs": runs, "simulated_s": round(float(simulated), 1),
                      "compile_s": round(compile_s, 2), "realtime_factor": round(float(simulated) / wall, 1),
                      "pass": result.passed}))


if __name__ == "__main__":
    main()
