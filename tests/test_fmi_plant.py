"""The HEV model for approval as an FMU (hdhils.fmi.plant, docs/fmi.md): hdhils's plant exported
with pythonfmu and run with FMPy in place of its own model, driven by the driver model and the
reference ECU (or an ECU FMU) once a frame; equal to hdhils's model with the same ECU at the same
frame; FMPy's validation and simulation; the operation check and a fuel-economy mode on it; bad
FMUs and bindings; a failing step."""
import json
import math

import numpy as np
import pytest

from hdhils import provenance
from hdhils.cycles import load_cycle
from hdhils.errors import HdhilsError
from hdhils.fmi.instance import fmu_description
from hdhils.fmi.plant import PlantFmuFailed, PlantFmuSimulate, load_plant_binding, reference_ecu_side
from hdhils.params import reference
from hdhils.sim import simulator
from test_cli import assert_user_error, hdhils

JE05 = load_cycle("je05")
SPEED = {"parallel": "Speed_Out", "series": "Vehicle_Speed"}


@pytest.fixture(scope="module")
def plants(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plant")
    out = {}
    for model in ("parallel", "series"):
        out[model] = folder / f"{model}_plant.fmu"
        r = hdhils("export-fmu", model, "--part", "plant", "-o", out[model])
        assert r.returncode == 0, r.stderr
    out["ecu"] = folder / "parallel_ecu.fmu"
    assert hdhils("export-fmu", "parallel", "-o", out["ecu"]).returncode == 0
    return out


def _first(seconds: float):
    keep = JE05.time_s <= seconds
    return JE05.time_s[keep], JE05.speed_kmh[keep], JE05.grade_pct[keep]


@pytest.mark.parametrize("model, seconds", [("parallel", 150), ("series", 80)])
def test_the_plant_fmu_gives_the_run_of_hdhils_model_with_the_ecu_at_the_same_frame(plants, model, seconds):
    """JE05's first seconds: the plant FMU with the reference ECU stepped once a 10 ms frame, and
    hdhils's model in its compiled loop with the same ECU at the same frame. The one difference is
    the driver model, once a frame outside the FMU against every 0.5 ms inside the loop: the issue's
    figures, vehicle speed r2 >= 0.9999 and fuel within 0.5 % (measured: r2 0.99999999, fuel
    -0.004 % on 300 s of the parallel model)."""
    ps = reference(model)
    t, v, grade = _first(seconds)
    via_fmu = PlantFmuSimulate(plants[model], None, 0.01)(ps, t, v, grade_pct=grade, soc_pct=55.0)
    native = simulator(model)(ps, t, v, grade_pct=grade, soc_pct=55.0, external_ecu=reference_ecu_side(ps, 0.01),
                              frame_s=0.01)
    a, b = via_fmu.channels[SPEED[model]], native.channels[SPEED[model]]
    assert a.shape == b.shape and b.max() > 20.0
    assert np.corrcoef(a, b)[0, 1] ** 2 >= 0.9999
    assert abs(via_fmu.fuel_l / native.fuel_l - 1.0) <= 0.005
    assert via_fmu.channels["RESS_SOC"][0] == 55.0 and set(native.channels) <= set(via_fmu.channels)


def test_the_exported_plant_passes_fmpy_validation_and_runs_in_fmpy_alone(plants):
    """FMUs other tools take: FMPy's validation finds no problem, and FMPy's own simulate runs the
    plant and the ECU each on its own (one second, inputs at their start values)."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    for fmu in (plants["parallel"], plants["series"], plants["ecu"]):
        assert validate_fmu(str(fmu)) == [], fmu
        result = simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.01)
        assert len(result) >= 100 and result["time"][-1] == pytest.approx(1.0)
    md = fmu_description(plants["parallel"])
    assert md.defaultExperiment.stepSize == "0.01" or float(md.defaultExperiment.stepSize) == 0.01


def test_simulate_with_the_plant_fmu_and_the_ecu_fmu_names_both_in_the_provenance(plants, tmp_path):
    """hdhils as the procedure engine around FMUs alone: the plant FMU and the ECU FMU driven by
    the driver model; the run's provenance names both by their hashes."""
    out, cycle = tmp_path / "run.csv", tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{s},{min(s, 20) * 1.5}\n" for s in range(31)))
    r = hdhils("simulate", "parallel", "--cycle", cycle, "--model-fmu", plants["parallel"], "--ecu-fmu", plants["ecu"],
               "-o", out)
    assert r.returncode == 0, r.stderr
    made, why = provenance.read(out)
    assert made["model"]["kind"] == "fmu" and made["model"]["modelIdentifier"] == "HdhilsPlant", why
    assert made["model"]["sha256"] == provenance.file_sha256(plants["parallel"])
    assert made["ecu"]["kind"] == "fmu" and made["valid"] is True
    speed = np.genfromtxt(out, delimiter=",", names=True)["Speed_Out"]
    assert speed.max() > 25.0


def test_check_sils_on_the_plant_fmu_gives_hdhils_model_figures_and_is_the_prerequisite_of_that_model(plants,
                                                                                                         tmp_path):
    """``check --mode sils --model-fmu``: the operation check's run with the plant FMU; its figures
    those of hdhils's model with the reference ECU at the same frame (each slope and r2 within
    0.003: the driver once a frame; measured within 0.0015 before session 16, within 0.0027 since,
    motor torque r2 0.90231 against 0.90503, the reference ECU's motor level decided on the driver's
    demand sampled once a frame), but the current's r2 within 0.015 (0.84500 against 0.85820 since
    session 16: at the motor's least torque Sheet 1's 0 % columns draw +5 kW at 6000 r/min where a
    command just into regeneration gives -5 kW, and the frame's sampling moves which rows see which;
    the SOC and voltage, its integrals, agree within 0.0003); the check's record names the FMU, and
    a procedure with another model (hdhils's own) does not take it."""
    from hdhils.procedures import operation_check as oc
    from hdhils.procedures import prerequisites, sils

    out = tmp_path / "check.json"
    r = hdhils("check", "parallel", "--mode", "sils", "--model-fmu", plants["parallel"], "--json", out)
    assert r.returncode in (0, 3), r.stderr
    doc = json.loads(out.read_text())
    ps = reference("parallel")
    native = oc.check_results("parallel", *sils.run_parallel_sils(
        external_ecu=reference_ecu_side(ps, 0.01, matched_shifts=False), frame_s=0.01))
    by_item = {i.item: i for i in native.items}
    judged = [i for i in doc["items"] if not i.get("input")]
    assert len(judged) == len(native.items)
    for item in judged:
        ours = by_item[item["item"]].regression
        assert item["slope"] == pytest.approx(ours.slope, abs=0.003), item["item"]
        assert item["r2"] == pytest.approx(ours.r2, abs=0.015 if item["item"] == "RESS current" else 0.003), \
            item["item"]
    assert doc["provenance"]["model"]["kind"] == "fmu"
    assert doc["provenance"]["ecu"]["kind"] == "reference-frame"
    own = prerequisites.operation_check("parallel", out)
    assert own.status == prerequisites.NOT_SHOWN and "not the one behind these figures" in own.evidence
    model = doc["provenance"]["model"]
    theirs = prerequisites.operation_check("parallel", out, model_record=model)
    assert theirs.status == (prerequisites.PASS if doc["pass"] else prerequisites.FAIL), theirs.evidence
    none = prerequisites.operation_check("parallel", None, model_record=model)
    assert none.status == prerequisites.NOT_SHOWN and "--model-fmu" in none.evidence


def test_a_fuel_economy_mode_runs_unchanged_on_the_plant_fmu(plants):
    """Ch.3's SOC search (§3-4) on the plant FMU, through its initial-SOC parameter: a short mode
    (JE05's first 240 s) gives the figures of hdhils's model with the same ECU at the same frame
    (km/L within 1 %, the SOC found within 0.5 point: the issue's figures for a procedure on
    another ECU path; the driver once a frame the one difference)."""
    from hdhils.cycles import Cycle
    from hdhils.procedures.fuel_economy import Mode, nominal_voltage_v, run_mode

    ps = reference("parallel")
    t, v, grade = _first(240)
    mode = Mode("city", Cycle("je05-240", t, v, grade, "JE05's first 240 s"), True)
    settings = dict(nominal_v=nominal_voltage_v(ps), density_kg_l=0.83, lower_heating_value_j_kg=43.0e6)
    fmu = run_mode(ps, mode, "AMT", simulate=PlantFmuSimulate(plants["parallel"], None, 0.01), **settings)

    def native(ps_, time_s, speed_kmh, **options):
        return simulator("parallel")(ps_, time_s, speed_kmh, external_ecu=reference_ecu_side(ps_, 0.01),
                                     frame_s=0.01, **options)

    own = run_mode(ps, mode, "AMT", simulate=native, **settings)
    assert len(fmu.iterations) >= 2 and fmu.balanced == own.balanced
    assert abs(fmu.km_per_l / own.km_per_l - 1.0) <= 0.01
    assert abs(fmu.initial_soc_pct - own.initial_soc_pct) <= 0.5


def test_a_failing_step_raises_with_the_time_and_the_fmus_message_and_keeps_the_run(plants):
    """The plant FMU refuses a step that is not its frame (hdhils's plant steps by the frame it was
    built for): the error names the time and the FMU's own message; the run to that point is kept."""
    ps = reference("parallel")
    t, v, _ = _first(5)
    with pytest.raises(PlantFmuFailed) as failed:
        PlantFmuSimulate(plants["parallel"], None, 0.02)(ps, t, v)
    assert "at 0.000 s" in str(failed.value) and "steps by its frame" in str(failed.value)
    assert failed.value.run.time_s.size == 1 and math.isfinite(failed.value.run.channels["Speed_Out"][0])


def test_bad_plant_fmus_and_bindings_are_refused_before_the_work(plants, tmp_path):
    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n1,0\n2,0\n")
    out = tmp_path / "run.csv"

    def refused(*extra, says):
        assert_user_error(hdhils("simulate", "parallel", "--cycle", cycle, "-o", out, *extra), says)
        assert not out.exists()

    bad = tmp_path / "bad.toml"
    bad.write_text('model = "parallel"\n[[output]]\nport = "Speed_Out"\nvariable = "NoSuchVariable"\n')
    refused("--model-fmu", plants["parallel"], "--model-binding", bad, says="'NoSuchVariable' is not in the FMU")
    unbound = tmp_path / "unbound.toml"
    unbound.write_text('model = "parallel"\n[[output]]\nport = "Speed_Out"\nvariable = "Speed_Out"\n')
    refused("--model-fmu", plants["parallel"], "--model-binding", unbound, says="no FMU variable bound for ACCkaido")
    wrong = tmp_path / "wrong.toml"
    wrong.write_text('model = "parallel"\n[[input]]\nport = "ACCkaido"\nvariable = "Speed_Out"\n')
    refused("--model-fmu", plants["parallel"], "--model-binding", wrong,
            says="is output Real; expected a real-number input")
    refused("--model-fmu", plants["series"], says="no FMU variable bound for")
    refused("--model-fmu", tmp_path / "missing.fmu", says="missing.fmu: cannot read")
    refused("--model-fmu", plants["parallel"], "--frame-ms", "20", says="steps by 10 ms")
    refused("--model-binding", bad, says="--model-binding: goes with --model-fmu")
    ps = reference("parallel")
    md = fmu_description(plants["parallel"])
    table = tmp_path / "table.toml"
    table.write_text('model = "parallel"\n[parameters]\ninitial_soc_pct = "eg_m_SIM"\n')
    with pytest.raises(HdhilsError, match="is a table"):
        load_plant_binding(table, ps, md, plants["parallel"])


def test_the_binding_template_of_a_plant_fmu_is_a_binding(plants, tmp_path):
    """``fmu-info --binding-template MODEL --part plant``: for hdhils's own plant FMU every port is
    bound by name, and the file read back is the default binding; for an FMU of the other model the
    required ports are marked."""
    r = hdhils("fmu-info", plants["parallel"], "--binding-template", "parallel", "--part", "plant")
    assert r.returncode == 0, r.stderr
    assert 'variable = "UNBOUND"' not in r.stdout
    bind = tmp_path / "bind.toml"
    bind.write_text(r.stdout)
    ps = reference("parallel")
    md = fmu_description(plants["parallel"])
    given, default = load_plant_binding(bind, ps, md, plants["parallel"]), load_plant_binding(None, ps, md,
                                                                                            plants["parallel"])
    assert (given.inputs, given.outputs, given.initial_soc, given.parameter_set) == \
        (default.inputs, default.outputs, default.initial_soc, default.parameter_set)
    other = hdhils("fmu-info", plants["series"], "--binding-template", "parallel", "--part", "plant")
    assert other.returncode == 0 and "REQUIRED" in other.stdout


def test_verify_runs_its_hils_side_on_the_plant_fmu(plants, tmp_path):
    """``verify --model-fmu``: the one heap driven by the record's pedals, gear and clutch and the
    entire JE05 by the driver model with the record's gears, on the plant FMU with the reference ECU
    once a frame. The example vehicle test gives the figures of hdhils's own HILS side (the
    example's verdict: every criterion met; here the full condition's vehicle speed r2 > 0.999,
    W and FE ratios within their limits), and the HILS side is named as the FMU, not shown."""
    from test_verification import FULL, ONE_HEAP

    out = tmp_path / "v.json"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--max-lag-s", "0.5", "--model-fmu",
               plants["parallel"], "--json", out)
    assert r.returncode == 3, r.stderr
    doc = json.loads(out.read_text())
    assert doc["criteria_met"] is True, r.stdout
    full = doc["full"]
    assert full["items"]["vehicle_speed"]["r2"] > 0.999 and 0.97 <= full["work_ratio"] and full["fe_ratio"] <= 1.03
    side = next(p for p in doc["prerequisites"] if p["short"] == "HILS side")
    assert side["status"] == "not shown" and "the model FMU parallel_plant.fmu" in side["evidence"]
    assert doc["provenance"]["model"]["kind"] == "fmu" and doc["provenance"]["ecu"]["kind"] == "reference-frame"


def test_hil_lockstep_with_the_ecu_fmu_logs_the_run_as_a_hil_run(plants, tmp_path):
    """``hil --lockstep --ecu-fmu``: the HILS loop's log (MDF4), summary and validity with a virtual
    ECU in place of the bus; the run is the one ``simulate --ecu-fmu`` makes (the same vehicle
    speed), and its provenance names the FMU. Without --lockstep it is refused."""
    out, summary, run = tmp_path / "run.mf4", tmp_path / "hil.json", tmp_path / "run.csv"
    r = hdhils("hil", "--cycle", "je05", "--duration", "60", "--lockstep", "--ecu-fmu", plants["ecu"], "-o", out,
               "--json", summary)
    assert r.returncode == 0, r.stderr
    doc = json.loads(summary.read_text())
    assert doc["valid"] is True and doc["frames"] == 6000 and doc["provenance"]["ecu"]["kind"] == "fmu"
    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{t:g},{s:g}\n" for t, s in zip(*_first(60)[:2])))
    assert hdhils("simulate", "parallel", "--cycle", cycle, "--ecu-fmu", plants["ecu"], "-o", run).returncode == 0
    from hdhils.records import read_record

    logged = read_record(out)
    speed = np.genfromtxt(run, delimiter=",", names=True)["Speed_Out"]
    assert logged.time_s.size >= 600 and speed.max() > 10.0
    distance = float(np.genfromtxt(run, delimiter=",", names=True)["Distance"][-1])
    assert doc["distance_km"] == pytest.approx(distance, abs=1e-6)  # the CSV's 6 decimals
    assert_user_error(hdhils("hil", "--cycle", "je05", "--duration", "5", "--ecu-fmu", plants["ecu"], "-o",
                             tmp_path / "x.mf4"), "add --lockstep")


def test_fmi3_fmus_are_built_validated_and_give_the_fmi2_run(plants, tmp_path):
    """``export-fmu --fmi 3`` (pythonfmu3): the ECU and the plant as FMI 3.0 co-simulation FMUs,
    which FMPy's validation accepts (the independent ``time`` declared); run together they give the
    FMI 2.0 FMUs' run to the bit (the same code through Float64 in place of Real)."""
    from fmpy.validation import validate_fmu

    fmi3 = {}
    for part in ("ecu", "plant"):
        fmi3[part] = tmp_path / f"{part}3.fmu"
        r = hdhils("export-fmu", "parallel", "--part", part, "--fmi", "3", "-o", fmi3[part])
        assert r.returncode == 0 and "FMI 3.0" in r.stdout, r.stderr
        assert validate_fmu(str(fmi3[part])) == [] and fmu_description(fmi3[part]).fmiVersion == "3.0"
    ps = reference("parallel")
    t, v, grade = _first(60)
    runs = []
    for plant, ecu in ((fmi3["plant"], fmi3["ecu"]), (plants["parallel"], plants["ecu"])):
        from hdhils.fmi.ecu import FmuSimulate

        simulate = FmuSimulate(PlantFmuSimulate(plant, None, 0.01), ecu, None, "parallel", 0.01)
        runs.append(simulate(ps, t, v, grade_pct=grade))
    assert runs[0].ecu_events == () and runs[0].channels["Speed_Out"].max() > 30.0
    assert np.array_equal(runs[0].channels["Speed_Out"], runs[1].channels["Speed_Out"])
    assert runs[0].fuel_l == runs[1].fuel_l


def test_simulate_keeps_the_run_to_a_plant_fmus_failure(plants, tmp_path, monkeypatch, capsys):
    """A plant FMU that fails mid-run (here made to fail at 5 s): ``simulate`` writes the run to
    that point, its provenance invalid with the reason (the time and the FMU's message), says so on
    stderr and exits 1."""
    from hdhils.cli import main
    from hdhils.fmi import plant as plant_module

    step = plant_module.FmuPlant.step

    def failing(self, t, inputs):
        if t >= 5.0 - 1e-9:
            raise PlantFmuFailed(f"{self.path}: the plant FMU failed at {t:.3f} s: injected")
        step(self, t, inputs)

    monkeypatch.setattr(plant_module.FmuPlant, "step", failing)
    cycle, out = tmp_path / "c.csv", tmp_path / "run.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{s},{min(s, 10) * 2.0}\n" for s in range(21)))
    assert main(["simulate", "parallel", "--cycle", str(cycle), "--model-fmu", str(plants["parallel"]),
                 "-o", str(out)]) == 1
    assert "failed at 5.000 s: injected; the run to that point written, marked invalid" in capsys.readouterr().err
    made, why = provenance.read(out)
    assert made["valid"] is False and "failed at 5.000 s: injected" in made["reasons"][0], why
    time_s = np.genfromtxt(out, delimiter=",", names=True)["time_s"]
    assert time_s[-1] == pytest.approx(5.0) and time_s[0] == 0.0
