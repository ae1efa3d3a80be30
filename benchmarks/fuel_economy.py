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

from hdhils.cycles import load_cycle
from hdhils.params import reference
from hdhils.procedures.categories import category_spec
from hdhils.procedures.fuel_economy import fuel_economy
from hdhils.sim import parallel_sils, series_sils

SETUP = {"parallel": ("T5", "AMT", parallel_sils.simulate), "series": ("BR5", "none", series_sils.simulate)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--vehicle", choices=sorted(SETUP), default="parallel")
    vehicle = parser.parse_args().vehicle
    category, transmission, simulate = SETUP[vehicle]
    ps = reference(vehicle)
    cycle = load_cycle("je05")
    t0 = time.perf_counter()
    simulate(ps, cycle.time_s[:3], cycle.speed_kmh[:3])
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = fuel_economy(ps, category_spec(category), transmission)
    wall = time.perf_counter() - t0
    runs = sum(len(m.iterations) for m in result.modes.values())
    simulated = sum(len(m.iterations) * (m.run.time_s[-1] - m.run.time_s[0]) for m in result.modes.values())
    print(json.dumps({"vehicle": vehicle, "wall_s": round(wall, 2), "runs": runs, "simulated_s": round(float(simulated), 1),
                      "compile_s": round(compile_s, 2), "realtime_factor": round(float(simulated) / wall, 1),
                      "pass": result.passed}))


if __name__ == "__main__":
    main()
