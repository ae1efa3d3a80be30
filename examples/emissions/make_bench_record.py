"""A synthetic engine-bench run for ``hdhils emission-validate`` (Kokujikan No. 281, Ch.4 §9-3), so
that a new user can validate without a test cell:

    python examples/emissions/make_bench_record.py     # writes cycle.csv and bench.mf4 beside it
    hdhils emission-validate examples/emissions/cycle.csv examples/emissions/bench.mf4 --vehicle parallel \\
        --emissions examples/emissions/masses.csv

``cycle.csv`` (with its provenance, ``cycle.csv.provenance.json``) is what ``hdhils emission-cycle
-o cycle.csv`` writes for the embedded parallel vehicle (a test holds the two equal): a cycle of
hdhils's SILS, NOT VALID FOR APPROVAL, so the validation's verdict is not PASS either. ``bench.mf4`` is an ASAM MDF4 record of a bench that follows
it: 10 Hz, from 6 s before the cycle to 6 s after, the cycle read 1.2 s late (the dynamometer's lag,
which ``--time-shift auto`` finds), the torque 2 % short, noise 8 r/min and 4 Nm (normal, seed 2007).
``masses.csv`` holds emission masses invented for the illustration (of the order of a diesel
truck's over JE05), not measurements.
"""
import os
from pathlib import Path

import numpy as np

from hdhils.cli import main as hdhils
from hdhils.csvio import columns_file
from hdhils.procedures.measurement_cycle import read_cycle

HERE = Path(__file__).resolve().parent
LAG_S, TORQUE_SCALE, RATE_HZ, PAD_S = 1.2, 0.98, 10.0, 6.0
NOISE_RPM, NOISE_NM = 8.0, 4.0


def main() -> None:
    os.chdir(HERE)  # the cycle's provenance names it as a user here makes it: 'hdhils emission-cycle -o cycle.csv'
    hdhils(["emission-cycle", "-o", "cycle.csv"])  # exit 3: the cycle is not valid for approval
    cycle = read_cycle(HERE / "cycle.csv")
    t = np.round(np.arange(cycle.time_s[0] - PAD_S, cycle.time_s[-1] + PAD_S + 1e-9, 1.0 / RATE_HZ), 6)
    rng = np.random.default_rng(2007)
    speed = np.interp(t - LAG_S, cycle.time_s, cycle.columns["engine_speed_rpm"]) + rng.normal(0, NOISE_RPM, t.size)
    torque = TORQUE_SCALE * np.interp(t - LAG_S, cycle.time_s, cycle.columns["engine_torque_nm"]) \
        + rng.normal(0, NOISE_NM, t.size)
    (HERE / "bench.mf4").write_bytes(columns_file("bench.mf4", t, {"engine_speed_rpm": speed,
                                                                   "engine_torque_nm": torque}))
    print(f"wrote {HERE / 'cycle.csv'} and {HERE / 'bench.mf4'}")


if __name__ == "__main__":
    main()
