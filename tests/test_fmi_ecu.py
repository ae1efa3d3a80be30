"""An ECU as an FMU (hdhils.fmi, docs/fmi.md): hdhils's reference ECU exported with pythonfmu, run
with FMPy in place of the reference ECU model through the binding, equal to the same ECU outside
the model at the same frame; FMPy's validation; bad FMUs and bindings; a failing doStep released."""
import json
import zipfile

import numpy as np
import pytest

from hdhils import provenance
from hdhils.cycles import load_cycle
from hdhils.errors import HdhilsError
from hdhils.fmi.ecu import FmuEcu, fmu_description, load_binding
from hdhils.hil.emulator import reference_ecu
from hdhils.hil.loop import with_firing
from hdhils.params import reference
from hdhils.sim import simulator
from test_cli import assert_user_error, hdhils

JE05 = load_cycle("je05")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu")
    out = {}
    for model in ("parallel", "series"):
        out[model] = folder / f"{model}_ecu.fmu"
        r = hdhils("export-fmu", model, "-o", out[model])
        assert r.returncode == 0, r.stderr
    return out


@pytest.mark.parametrize("model, seconds", [("parallel", 120), ("series", 60)])
def test_the_ecu_fmu_gives_the_run_of_the_same_ecu_outside_the_model(fmus, model, seconds):
    """JE05's first seconds: the FMU of the reference ECU against hdhils's plant, and the same ECU
    stepped outside the model at the same 10 ms frame: the same run (to the bit here: the same code
    through FMPy's float64 values); no release."""
    ps = reference(model)
    keep = JE05.time_s <= seconds
    t, v = JE05.time_s[keep], JE05.speed_kmh[keep]
    simulate = simulator(model)
    md = fmu_description(fmus[model])
    side = FmuEcu(fmus[model], load_binding(None, model, md, fmus[model]), md, frame_s=0.01)
    try:
        via_fmu = simulate(ps, t, v, external_ecu=side, frame_s=0.01)
    finally:
        side.close()
    ecu = reference_ecu(ps, 0.01)
    native = simulate(ps, t, v, external_ecu=lambda time_s, values: with_firing(ecu.step(values)), frame_s=0.01)
    assert side.state.events == [] and side.frames == round(seconds / 0.01)
    speed = "Speed_Out" if model == "parallel" else "Vehicle_Speed"
    assert np.array_equal(via_fmu.channels[speed], native.channels[speed]) and via_fmu.fuel_l == native.fuel_l
    assert via_fmu.channels[speed].max() > 20.0  # it drove


def test_the_exported_fmu_passes_fmpy_validation(fmus):
    """The FMU other tools can take: FMPy's own validation finds no problem (pythonfmu 0.7 alone
    leaves out ModelStructure/InitialUnknowns, which FMPy refuses)."""
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus["parallel"])) == []
    md = fmu_description(fmus["parallel"])
    names = [v.name for v in md.modelVariables]
    assert len(names) == len(set(names)) and "shift_p_in" in names and "shift_p" in names


def test_simulate_with_an_ecu_fmu_names_it_in_the_provenance(fmus, tmp_path):
    """The run's provenance names the FMU; the process ends cleanly every time (with the pythonfmu
    FMU's library inside the interpreter, its teardown aborted the process in about 2 of 10 runs:
    a command that loaded an FMU now ends without it)."""
    out = tmp_path / "run.csv"
    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{s},{min(s, 20) * 1.5}\n" for s in range(31)))
    for _ in range(5):
        r = hdhils("simulate", "parallel", "--cycle", cycle, "--ecu-fmu", fmus["parallel"], "-o", out)
        assert r.returncode == 0, r.stderr
    made, why = provenance.read(out)
    assert made["ecu"]["kind"] == "fmu" and made["ecu"]["modelIdentifier"] == "HdhilsReferenceEcu", why
    assert made["ecu"]["sha256"] == provenance.file_sha256(fmus["parallel"]) and made["valid"] is True
    assert made["ecu"]["fmiVersion"] == "2.0" and made["ecu"]["guid"]


def test_a_failing_do_step_is_released_and_the_run_invalid(fmus, tmp_path):
    """The FMU was built for 10 ms: asked for 20 ms steps its doStep fails; every command goes to its
    safe default from the first frame, the run is written, marked invalid, exit 3."""
    out = tmp_path / "run.csv"
    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n5,10\n")
    r = hdhils("simulate", "parallel", "--cycle", cycle, "--ecu-fmu", fmus["parallel"], "--frame-ms", "20", "-o", out)
    assert r.returncode == 3 and "FMU doStep failed at 0.000 s" in r.stdout and "run INVALID" in r.stdout, r.stdout
    made, _ = provenance.read(out)
    assert made["valid"] is False and "fail release" in made["reasons"][0]


def test_bad_fmus_and_bindings_are_one_line_errors(fmus, tmp_path):
    out = tmp_path / "run.csv"
    base = ["simulate", "parallel", "--cycle", "je05", "-o", out]
    assert_user_error(hdhils(*base, "--ecu-fmu", tmp_path / "none.fmu"), "none.fmu: cannot read")
    text = tmp_path / "text.fmu"
    text.write_text("not a zip")
    assert_user_error(hdhils(*base, "--ecu-fmu", text), "text.fmu: expected an FMU (FMI 2.0 or 3.0 co-simulation)")
    binding = tmp_path / "b.toml"
    binding.write_text('model = "parallel"\n[[from_ecu]]\nport = "ACCkaido"\nvariable = "Throttle"\n')
    assert_user_error(hdhils(*base, "--ecu-fmu", fmus["parallel"], "--ecu-binding", binding),
                      "b.toml: from_ecu[0]: signal 'Throttle' is not in the FMU parallel_ecu.fmu's Real inputs and "
                      "outputs")
    binding.write_text('model = "parallel"\n[[from_ecu]]\nport = "ACCkaido"\nvariable = "Speed_Out"\n')
    assert_user_error(hdhils(*base, "--ecu-fmu", fmus["parallel"], "--ecu-binding", binding),
                      "signal 'Speed_Out' is one of the FMU", "not among its fmu outputs")
    binding.write_text('model = "parallel"\n[[from_ecu]]\nport = "ACCkaido"\nvariable = "ACCkaido"\n')
    assert_user_error(hdhils(*base, "--ecu-fmu", fmus["parallel"], "--ecu-binding", binding),
                      "from_ecu: no binding for")
    binding.write_text('model = "series"\n')
    assert_user_error(hdhils(*base, "--ecu-fmu", fmus["parallel"], "--ecu-binding", binding),
                      "model: expected 'parallel' (the vehicle's), found 'series'")
    assert_user_error(hdhils(*base, "--ecu-binding", binding), "--ecu-binding: goes with --ecu-fmu")
    assert_user_error(hdhils(*base, "--frame-ms", "20"), "--frame-ms: goes with --ecu-fmu")
    assert_user_error(hdhils(*base, "--ecu-fmu", fmus["parallel"], "--frame-ms", "0.7"),
                      "--frame-ms: expected a whole number of 0.5 ms steps")
    assert_user_error(hdhils("export-fmu", "parallel", "-o", tmp_path / "x.zip"), "expected an .fmu output file")
    # the procedures check the FMU before their runs
    assert_user_error(hdhils("fuel-economy", "--ecu-fmu", text, "--json", tmp_path / "fe.json"), "expected an FMU")
    assert_user_error(hdhils("emission-cycle", "--ecu-fmu", tmp_path / "none.fmu", "-o", tmp_path / "c.csv"),
                      "none.fmu: cannot read")
    assert_user_error(hdhils("fuel-economy", "--ecu-fmu", fmus["parallel"], "--fitted-constants", binding),
                      "--fitted-constants: the reference ECU's constants; --ecu-fmu replaces that ECU")
    assert not out.exists()
    with zipfile.ZipFile(fmus["parallel"]) as z:  # the FMU carries the set it was made for
        meta = json.loads(z.read("resources/hdhils_ecu.json"))
    assert meta["parameters_sha256"] == reference("parallel").sha256() and meta["frame_s"] == 0.01
    with pytest.raises(HdhilsError, match="expected an FMU"):
        fmu_description(text)


def test_the_operation_check_runs_with_an_ecu_fmu(fmus, tmp_path):
    """check --mode sils --ecu-fmu: the model run by the ECU FMU on Attached Sheet 3's speed, checked
    against Table 1, the FMU named in the JSON's provenance; such a check is not taken as the
    reference ECU model's (Ch.1 §8) in this version; --ecu-fmu goes with --mode sils only."""
    from hdhils.procedures import prerequisites

    out = tmp_path / "check.json"
    r = hdhils("check", "parallel", "--mode", "sils", "--ecu-fmu", fmus["parallel"], "--json", out)
    assert r.returncode == 3 and "overall: FAIL" in r.stdout, r.stderr
    doc = json.loads(out.read_text())
    assert doc["provenance"]["ecu"]["kind"] == "fmu" and len(doc["items"]) == 8
    shown = prerequisites.operation_check("parallel", out)
    assert shown.status == "not shown" and "not the reference ECU model for SILS" in shown.evidence
    assert_user_error(hdhils("check", "parallel", "--mode", "replay", "--ecu-fmu", fmus["parallel"]),
                      "--ecu-fmu: goes with --mode sils")
    assert_user_error(hdhils("check", "parallel", "--mode", "sils", "--ecu-fmu", fmus["parallel"], "--shifts",
                             "matched"), "--shifts: the reference ECU model's configuration")


def test_fmu_info_lists_the_variables_and_writes_a_binding_to_fill_in(fmus, tmp_path):
    """fmu-info: the FMU's identity and variables; --binding-template: every port, bound by name
    where the FMU has the variable (all of them for hdhils's own), the rest UNBOUND; the template
    as given gives the default binding's run."""
    r = hdhils("fmu-info", fmus["parallel"])
    assert r.returncode == 0 and "modelIdentifier HdhilsReferenceEcu" in r.stdout
    assert any(line.split()[:3] == ["shift_p_in", "input", "Real"] for line in r.stdout.splitlines())
    template = hdhils("fmu-info", fmus["parallel"], "--binding-template", "parallel").stdout
    assert "UNBOUND" not in template.split("\n", 1)[1] and 'variable = "shift_p_in"' in template
    series = hdhils("fmu-info", fmus["parallel"], "--binding-template", "series").stdout
    assert 'port = "ECU_Tq_ref_In"\nvariable = "UNBOUND"' in series  # the parallel ECU has no series commands
    binding = tmp_path / "bind.toml"
    binding.write_text(template)
    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{s},{min(s, 20) * 1.5}\n" for s in range(31)))
    runs = []
    for extra in ((), ("--ecu-binding", binding)):
        out = tmp_path / f"run{len(runs)}.csv"
        assert hdhils("simulate", "parallel", "--cycle", cycle, "--ecu-fmu", fmus["parallel"], *extra,
                      "-o", out).returncode == 0
        runs.append(out.read_text())
    assert runs[0] == runs[1]


def test_a_procedures_runs_each_start_a_fresh_fmu(fmus):
    """fuel-economy / emission-cycle --ecu-fmu: the procedure's simulate runs the FMU, a new instance
    per run (each SOC-search iteration starts the ECU anew): a running mode of JE05's first 120 s
    gives the figures of the same ECU outside the model; an FMU whose doStep fails (asked for 20 ms
    steps) leaves every run released, and the mode is not valid, its events counted."""
    from hdhils.cycles.cycle import Cycle
    from hdhils.fmi.ecu import FmuSimulate
    from hdhils.procedures.fuel_economy import Mode, run_mode

    ps = reference("parallel")
    keep = JE05.time_s <= 120
    mode = Mode("city", Cycle("je05-120", JE05.time_s[keep], JE05.speed_kmh[keep], np.zeros(keep.sum()), "test"),
                False)
    kw = dict(nominal_v=282.5, density_kg_l=0.835, lower_heating_value_j_kg=43e6)
    base = simulator("parallel")

    def native(ps_, t, v, **options):
        ecu = reference_ecu(ps_, 0.01)
        return base(ps_, t, v, external_ecu=lambda time_s, values: with_firing(ecu.step(values)), frame_s=0.01,
                    **options)

    via_fmu = run_mode(ps, mode, "AMT", simulate=FmuSimulate(base, fmus["parallel"], None, "parallel", 0.01), **kw)
    same = run_mode(ps, mode, "AMT", simulate=native, **kw)
    assert [vars(i) for i in via_fmu.iterations] == [vars(i) for i in same.iterations]
    assert via_fmu.km_per_l == same.km_per_l and via_fmu.released == 0
    failing = run_mode(ps, mode, "AMT", simulate=FmuSimulate(base, fmus["parallel"], None, "parallel", 0.02), **kw)
    assert failing.released > 0 and all(i.released > 0 for i in failing.iterations) and not failing.valid


def test_ctrl_c_during_an_fmus_step_interrupts_the_run_not_the_fmu(fmus):
    """Ctrl-C while an FMU is open is noted, not raised inside the FMU's own Python (which turned it
    into a failing doStep: an ECU FMU's commands released and the run going on); the step after it
    raises KeyboardInterrupt, and the last instance closed puts Python's handler back."""
    import signal

    from hdhils.fmi import instance

    md = fmu_description(fmus["parallel"])
    before = signal.getsignal(signal.SIGINT)
    side = FmuEcu(fmus["parallel"], load_binding(None, "parallel", md, fmus["parallel"]), md, frame_s=0.01)
    try:
        assert signal.getsignal(signal.SIGINT) is instance._note_interrupt
        values = {b.port: 0.0 for b in side.interface.to_ecu}
        side(0.0, values)
        instance._note_interrupt(signal.SIGINT, None)  # as the signal would
        with pytest.raises(KeyboardInterrupt):
            side(0.01, values)
        assert side.state.events == [] and side.failed is None  # not a release, not a failed FMU
    finally:
        side.close()
    assert signal.getsignal(signal.SIGINT) is before
