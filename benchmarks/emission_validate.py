"""The exhaust-emission commands' wall times (Ch.4), each a new process the way a user starts it.

    python benchmarks/emission_validate.py [--repeat N]

* ``emission_cycle_s``: ``hdhils emission-cycle -o cycle.csv`` on the embedded parallel vehicle, the
  compile cache warm (a first untimed run warms it); the JE05 runs of the SOC search (two on this
  vehicle) and the operation check of hdhils's own model beside them;
* ``wall_s``: ``hdhils emission-validate cycle.csv bench.csv --vehicle parallel --time-shift auto
  --json OUT`` on that 1830 s cycle against a 10 Hz bench record (the cycle read at t - 1.5 s,
  torque x 0.98, noise 10 r/min and 5 Nm; 18 300 rows of CSV);
* ``wall_mdf4_s``: the same with the record as ASAM MDF4 (includes asammdf's import, ~1.3 s here,
  most of it pandas);
* ``validate_call_s``: :func:`hdhils.procedures.emission_validation.validate` alone, in this
  process, on the records already read (the time-shift search, work and regressions).

and prints the best of ``--repeat`` runs of each as JSON. Targets of the Chapter 4 issue on two
cores: ``wall_s`` <= 1 s warm, ``emission_cycle_s`` <= 10 s warm.

Measured here (2 cores, 2026-12-16, a machine whose speed varies by ~40 % between runs):
emission_cycle_s 4.6-8.6 s, wall_s 0.48-0.8 s, wall_mdf4_s 1.1-2.3 s, validate_call_s 0.02-0.05 s.
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def timed(args, cwd) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "hdhils", *map(str, args)], cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    print(f"{wall:7.2f} s  hdhils {' '.join(map(str, args))}", file=sys.stderr)
    if done.returncode not in (0, 3):  # 3: a verdict that is not PASS, still a complete run
        sys.exit(f"hdhils {' '.join(map(str, args))} failed ({done.returncode}):\n{done.stderr}")
    return wall


def bench_record(cycle_path: Path, folder: Path) -> tuple[Path, Path]:
    from hdhils.csvio import columns_file
    from hdhils.records import read_record

    c = read_record(cycle_path)
    t = np.arange(c.time_s[0] - 6.0, c.time_s[-1] + 6.0 + 1e-9, 0.1)
    rng = np.random.default_rng(1)
    columns = {"engine_speed_rpm": np.interp(t - 1.5, c.time_s, c.columns["engine_speed_rpm"])
               + rng.normal(0, 10, t.size),
               "engine_torque_nm": np.interp(t - 1.5, c.time_s, c.columns["engine_torque_nm"]) * 0.98
               + rng.normal(0, 5, t.size)}
    paths = folder / "bench.csv", folder / "bench.mf4"
    for path in paths:
        data = columns_file(path, t, columns)
        (path.write_bytes if isinstance(data, bytes) else path.write_text)(data)
    return paths


def validate_call_s(cycle_path: Path, csv_path: Path) -> float:
    from hdhils.params import load
    from hdhils.procedures import emission_validation as ev
    from hdhils.procedures.measurement_cycle import read_cycle
    from hdhils.records import read_record

    cycle = read_cycle(cycle_path)
    bench = ev.bench_record(read_record(csv_path))
    max_nm, max_kw = ev.full_load_maxima(load("parallel"))
    t0 = time.perf_counter()
    v = ev.validate(cycle.time_s, cycle.columns, bench, max_torque_nm=max_nm, max_power_kw=max_kw)
    wall = time.perf_counter() - t0
    assert abs(v.time_shift_s - 1.5) < 1e-9, v.time_shift_s
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cycle = folder / "cycle.csv"
        timed(["emission-cycle", "-o", cycle], folder)  # warms the compile cache
        csv_path, mdf_path = bench_record(cycle, folder)
        validate = ["emission-validate", cycle, None, "--vehicle", "parallel", "--time-shift", "auto",
                    "--json", folder / "v.json"]
        figures = {
            "emission_cycle_s": min(timed(["emission-cycle", "-o", cycle], folder) for _ in range(args.repeat)),
            "wall_s": min(timed([a if a is not None else csv_path for a in validate], folder)
                          for _ in range(args.repeat)),
            "wall_mdf4_s": min(timed([a if a is not None else mdf_path for a in validate], folder)
                               for _ in range(args.repeat)),
            "validate_call_s": min(validate_call_s(cycle, csv_path) for _ in range(args.repeat)),
        }
        figures["time_shift_s"] = json.loads((folder / "v.json").read_text())["time_shift_s"]
    print(json.dumps({k: round(v, 3) for k, v in figures.items()}, indent=1))


if __name__ == "__main__":
    main()
