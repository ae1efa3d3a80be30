"""Write the synthetic component measurements of this folder.

    python examples/components/make_examples.py

They are sampled from the embedded parallel reference set (Attached Sheet 1) by
``hdhils.components.synthetic`` with seed 2026 and the noise stated in README.md, so that the
maps the procedures rebuild from them can be compared with the maps they came from.
"""
from pathlib import Path

import numpy as np

from hdhils.components import synthetic
from hdhils.params import reference

HERE = Path(__file__).resolve().parent
SEED = 2026


def generate() -> dict[str, str]:
    ps = reference("parallel")
    rng = np.random.default_rng(SEED)
    return {
        "engine_torque.csv": synthetic.engine_torque_csv(ps, rng),
        "engine_friction.csv": synthetic.engine_friction_csv(ps, rng),
        "engine_fuel.csv": synthetic.engine_fuel_csv(ps, rng),
        "motor.csv": synthetic.motor_csv(ps, rng),
        "battery.csv": synthetic.battery_csv(ps, rng),
    }


if __name__ == "__main__":
    for name, text in generate().items():
        (HERE / name).write_text(text)
        print(f"wrote {HERE / name}")
