"""A synthetic "vehicle test" for ``hdhils verify`` (Kokujikan No. 281, Ch.5), made from hdhils's own
parallel model so that a new user can run a verification without a test vehicle:

    python examples/verification/make_vehicle_test.py     # writes one_heap.csv and full.csv beside it
    hdhils verify --one-heap examples/verification/one_heap.csv --full examples/verification/full.csv

What makes it a vehicle and not the model itself (each a difference a real test has):

* a different accessory load: the "vehicle" is the embedded parallel set with 5 Nm more accessory
  torque (``accessory_loss`` - 5 Nm: a cooling fan and power steering, Ch.5 §5-1 names them; 8 Nm
  before session 16, whose reference ECU decides the motor's command in %: with 8 Nm and 6 Nm the
  entire JE05's electricity balances then differ by 0.0033 and, with the plant FMU as the HILS
  side, 0.0030 of the fuel energy, at or beyond §6-2-3's 0.003, and the example, made to meet every
  criterion with either HILS side, would not);
* a sensor lag of 0.2 s on every measured channel (the manipulation quantities are recorded
  without it: they are the commands);
* noise: vehicle speed 0.1 km/h, engine and motor speed 3 r/min, torques 2 Nm, voltage 0.3 V,
  current 1 A (normal, seed 2007);
* the entire JE05 sampled at 5 Hz, the 0.2 s that Ch.5 §4-3 allows at the most; the one heap at
  50 Hz, because its manipulation quantities drive the HILS side: the driver model's demand moves
  faster than a foot (its PI loop at 0.5 ms), and replayed from 5 Hz samples the motor torque of
  the same vehicle correlates with r² 0.80 only, from 50 Hz with 0.97 (measured with this script's
  vehicle and no noise).

The one heap is JE05's 1st to 121st second driven by the driver model; its accelerator and brake
are the driver's demand at the tyres over the pedals' full scales
(:func:`hdhils.sim.pedal_scales_n`), recorded with the gear and the clutch: the manipulation
quantities §4-3 asks for. The entire JE05 likewise. Both start at the set's initial SOC,
recorded as ``ress_soc_pct``.
"""
from pathlib import Path

import numpy as np

from hdhils.csvio import columns_csv
from hdhils.cycles import load_cycle
from hdhils.params import load
from hdhils.params.io import merge
from hdhils.params.paramset import RawValue
from hdhils.sim import pedal_scales_n, simulator

HERE = Path(__file__).resolve().parent
EXTRA_ACCESSORY_NM, LAG_S = 5.0, 0.2
ONE_HEAP_HZ, FULL_HZ = 50.0, 5.0
NOISE = {"speed_kmh": 0.1, "engine_speed_rpm": 3.0, "motor_speed_rpm": 3.0, "engine_torque_nm": 2.0,
         "motor_torque_nm": 2.0, "ress_voltage_v": 0.3, "ress_current_a": 1.0}
MEASURED = {"speed_kmh": "Speed_Out", "engine_speed_rpm": "Ne_rpm_Out", "engine_torque_nm": "Eng_Tq",
            "motor_speed_rpm": "Motor_Rev", "motor_torque_nm": "Motor_Tq", "ress_voltage_v": "RESS_Voltage",
            "ress_current_a": "RESS_Current", "ress_soc_pct": "RESS_SOC"}


def vehicle():
    ps = load("parallel")
    loss = np.asarray(ps["accessory_loss"], dtype=float) - EXTRA_ACCESSORY_NM
    vehicle_set, _ = merge(ps, {"accessory_loss": RawValue(loss, "a cooling fan and power steering")},
                           f"{ps.source}; accessory_loss - {EXTRA_ACCESSORY_NM:g} Nm (the example vehicle)")
    return vehicle_set


def vehicle_test(ps, time_s, speed_kmh, rng, rate_hz: float) -> str:
    run = simulator("parallel")(ps, time_s - time_s[0], speed_kmh, log_rate_hz=rate_hz)
    ch, t = run.channels, run.time_s + time_s[0]
    lag = int(round(LAG_S * rate_hz))
    full_drive_n, full_brake_n = pedal_scales_n(ps)
    force = ch["driver_force_N"]
    columns = {}
    for ours, theirs in MEASURED.items():
        values = np.concatenate((np.full(lag, ch[theirs][0]), ch[theirs][:-lag]))  # the sensor lag
        if ours == "ress_soc_pct":
            values = ch[theirs]
        columns[ours] = values + rng.normal(0.0, NOISE.get(ours, 0.0), t.size)
    columns.update(accelerator_pct=np.clip(force / full_drive_n * 100.0, 0.0, 100.0) + 0.0,  # + 0.0: no "-0"
                   brake_pct=np.clip(-force / full_brake_n * 100.0, 0.0, 100.0) + 0.0,
                   gear=ch["shift_p"], clutch_pct=ch["CL_q_1"])
    return columns_csv("time_s", t, columns, ".2f")


def main() -> None:
    rng = np.random.default_rng(2007)
    ps = vehicle()
    je05 = load_cycle("je05")
    heap = (je05.time_s >= 1.0) & (je05.time_s <= 121.0)
    (HERE / "one_heap.csv").write_text(vehicle_test(ps, je05.time_s[heap], je05.speed_kmh[heap], rng, ONE_HEAP_HZ))
    (HERE / "full.csv").write_text(vehicle_test(ps, je05.time_s, je05.speed_kmh, rng, FULL_HZ))
    print(f"wrote {HERE / 'one_heap.csv'} and {HERE / 'full.csv'}")


if __name__ == "__main__":
    main()
