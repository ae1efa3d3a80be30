"""What a new user waits for: the first runs with an empty compile cache.

    python benchmarks/cold_start.py [--keep DIR]

In a fresh cache folder (``HDHILS_CACHE_DIR``, so the user's own cache is neither used nor
touched) it times, each as a new process the way a user starts it:

* ``first_run_s``: the first ``hdhils fuel-economy`` (compiles the parallel kernel);
* ``reinstall_first_run_s``: the same command from a copy of the package in another folder with
  new file times, as a second virtual environment or a reinstall of the same sources has it
  (the compiled kernel must be found by the sources' content, not their path or time);
* ``user_vehicle_s``: ``hdhils fuel-economy`` on a vehicle of the user's own after the embedded
  one (engine and motor maps rebuilt by ``hdhils components`` from examples/components, of other
  sizes and values, the motor's varying with the voltage; the example battery, a 6 Ah pack, is
  left out: with it the city mode's SOC leaves 0-100 % at 571 s);
* ``warm_simulate_s``: ``hdhils simulate parallel --cycle je05 -o run.csv`` with the cache warm,
  the median of three runs (``warm_simulate_runs_s`` all three);
* ``series_first_run_s``: the first ``hdhils fuel-economy series`` (the series kernel).

and prints them as JSON, with the time of a fixed piece of Python (``python_1m_additions_ms``,
a million additions) to read them against: this virtual machine's speed varies 2-3x over a day.
Targets of the first-hour issue on two cores: first run <= 60 s, a
reinstall's first run <= 10 s, a user vehicle <= 10 s after the embedded one, the warm simulate
<= 3 s.

Measured here (2 cores, 2026-12-16, five runs over the session; this machine's speed varies by
~40 % from one run to the next): first run 36-47 s, reinstall 5.5-8.2 s, user vehicle 5.1-8.7 s,
warm simulate 3.3-5.2 s (the JE05 run itself 1.4-2.2 s of it), series first run 22-27 s. On
2026-12-17, the machine faster (1M additions 37-45 ms), two runs, one from a fresh clone: first run
19.8-22.1 s, reinstall 2.9-3.0 s, user vehicle 2.9-3.6 s, warm simulate 1.7-2.1 s (medians 1.72,
2.07), series first run 13.2-14.8 s. Where the warm simulate's time goes (cProfile, 2.1 s): the
compiled JE05 loop 0.67 s, numba's loading of its implementation modules at the cached kernel's
first call 0.52 s (its own cost for any cached function; scipy.linalg among them, by its BLAS
check), the imports 0.35 s, the CSV 0.28 s.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import hdhils

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "components"


def timed(args, env, cwd) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "hdhils", *args], env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    print(f"{wall:7.2f} s  hdhils {' '.join(args)}", file=sys.stderr)
    if done.returncode not in (0, 3):  # 3: a verdict that is not PASS, still a complete run
        sys.exit(f"hdhils {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return round(wall, 2)


def python_additions_ms() -> float:
    """The time of a million Python additions [ms]: how fast the machine is at the moment."""
    t0 = time.perf_counter()
    x = 0
    for i in range(1_000_000):
        x += i
    return round((time.perf_counter() - t0) * 1e3, 1)


def user_vehicle(env, cwd) -> str:
    e = str(EXAMPLES)
    steps = [["components", "engine", "--torque", f"{e}/engine_torque.csv", "--friction", f"{e}/engine_friction.csv",
              "--fuel", f"{e}/engine_fuel.csv", "--idle-rpm", "600", "--density-15", "0.835", "--zero-speed-row",
              "--merge", "parallel", "-o", "engine.toml"],
             ["components", "motor", f"{e}/motor.csv", "--max-speed-rpm", "9000", "-o", "motor.toml"],
             ["params", "merge", "engine.toml", "motor.toml", "-o", "vehicle.toml"]]
    for step in steps:
        timed(step, env, cwd)
    return "vehicle.toml"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--keep", help="use this folder for the cache and the files (default: a temporary one)")
    args = parser.parse_args()
    work = Path(args.keep or tempfile.mkdtemp(prefix="hdhils-cold-"))
    work.mkdir(parents=True, exist_ok=True)
    cache = work / "cache"
    shutil.rmtree(cache, ignore_errors=True)
    env = dict(os.environ, HDHILS_CACHE_DIR=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    figures = {"first_run_s": timed(["fuel-economy"], env, work)}

    copy = work / "reinstalled"
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(Path(hdhils.__file__).parent, copy / "hdhils")  # new path, new file times
    figures["reinstall_first_run_s"] = timed(["fuel-economy"], dict(env, PYTHONPATH=str(copy)), work)

    vehicle = user_vehicle(env, work)
    figures["user_vehicle_s"] = timed(["fuel-economy", vehicle, "--category", "T5"], env, work)
    runs = sorted(timed(["simulate", "parallel", "--cycle", "je05", "-o", "run.csv"], env, work) for _ in range(3))
    figures["warm_simulate_s"], figures["warm_simulate_runs_s"] = runs[1], runs
    figures["series_first_run_s"] = timed(["fuel-economy", "series"], env, work)
    figures["cores"] = os.cpu_count()
    figures["python_1m_additions_ms"] = python_additions_ms()
    print(json.dumps(figures))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
