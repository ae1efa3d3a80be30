"""Tables 2 and 3 of Ch.1 §9: the models' interface."""
import json

import pytest

from hdhils.sim.signals import signals
from test_cli import hdhils


@pytest.mark.parametrize("model, n_in, n_out", [("parallel", 30, 36), ("series", 29, 33)])
def test_counts_stated_under_the_tables(model, n_in, n_out):
    table = signals(model)
    assert sum(s.direction == "input" for s in table) == n_in
    assert sum(s.direction == "output" for s in table) == n_out
    for block in {s.block for s in table}:
        for direction in ("input", "output"):
            numbers = [s.number for s in table if s.block == block and s.direction == direction]
            assert numbers == list(range(1, len(numbers) + 1)), (block, direction)


def test_rows_as_printed():
    p = {(s.block, s.name): s for s in signals("parallel")}
    assert p["powertrain", "BR_TQ_N"].unit == "N" and p["powertrain", "BR_TQ_N"].remarks == "Tyre contact area"
    assert p["powertrain", "Distance"].unit == "km"  # the print's shifted "Model" column put it in RESS
    assert p["engine", "Ne out"].key == "Ne_out"
    assert p["motor", "Reduction_ON"].remarks == "0/1/2/3"
    s = {(x.block, x.name): x for x in signals("series")}
    assert s["engine_generator", "ECU_ref Power"].unit == "kW"
    assert s["engine_generator", "Engine_Start_active"].remarks == "ON/OFF"


def test_cli_json_lists_every_signal():
    r = hdhils("signals", "parallel", "--json", "-")
    doc = json.loads(r.stdout)
    assert r.returncode == 0 and len(doc) == 66
    assert set(doc[0]) == {"block", "direction", "number", "name", "key", "designation", "unit", "remarks"}
    assert sum(d["direction"] == "output" for d in doc) == 36
    r = hdhils("signals", "series")
    assert "29 inputs, 33 outputs" in r.stdout


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_a_run_logs_every_output(model):
    from hdhils.params import reference
    from hdhils.sim import simulator

    run = simulator(model)(reference(model), [0.0, 1.0, 2.0], [0.0, 2.0, 4.0])
    outputs = {s.key for s in signals(model) if s.direction == "output"}
    assert outputs <= set(run.channels)
    assert all(len(v) == len(run.time_s) for v in run.channels.values())
