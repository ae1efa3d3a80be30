"""Parameter sets: the embedded Attached Sheets, TOML and MATLAB round trips, validation."""
import json
import re
import shutil

import numpy as np
import pytest

from conftest import MATLAB_FIXTURES, REFERENCE_DIR
from hdhils.errors import ValidationError
from hdhils.params import SCHEMAS, dumps_m, dumps_toml, import_m, load, load_toml, reference
from hdhils.params.schema import GROUPS


@pytest.mark.parametrize("model, stem", [("parallel", "set_parame_p"), ("series", "set_parame_s")])
def test_importing_the_reconstructed_sheets_gives_exactly_the_embedded_sets(model, stem):
    ps, notes = import_m(MATLAB_FIXTURES / f"{stem}.m")
    assert ps.model == model
    assert ps.diff(reference(model)) == []
    assert ps.sha256() == reference(model).sha256()
    assert notes  # the published spellings (Ia, tcel, Motor_max_..., ill_...) are reported


def test_every_sheet_variable_has_a_spec_and_a_value():
    for model in ("parallel", "series"):
        ps = reference(model)
        assert list(ps) == list(SCHEMAS[model])
        for name in ps:
            spec = ps.spec(name)
            assert spec.group in GROUPS and spec.unit and spec.meaning
    assert len(SCHEMAS["parallel"]) == 132 and len(SCHEMAS["series"]) == 124


def test_derived_values_worked_by_hand():
    p = reference("parallel")
    assert p["W"] == pytest.approx(6000 * 9.80665, rel=1e-15)  # W = ms*g
    assert p["la"] == pytest.approx(36.0, rel=1e-12)  # (mu*W)/g = 0.006*6000
    assert p["lc"] == pytest.approx(0.004 * 4.0, rel=1e-12)  # Cd*A/g with Cd = 0.004*g
    assert p["j1"] == pytest.approx(6150 * 0.4 * 0.4, rel=1e-15)  # (ms+150)*rd*rd = 984
    assert p["SEISHI_masatu_tq"] == pytest.approx(36 * 9.80665 * 0.4 * 1.1, rel=1e-12)  # 155.337336
    assert p["nc"] == 40 / 22
    assert p["gear_rate"].tolist() == [0, 0, 1 / 6.7, 1 / 4.0, 1 / 2.3, 1 / 1.4, 1.0, 1 / 0.75, 1 / 0.75]
    assert p["gear_j"][2] == 0.3 + 0.07
    assert p["motor_elepower_drive"][4, 10, 0] == 95e3  # [3 7 ... 95] * 10^3 W
    assert p["motor_elepower_reduction"][4, 10, 2] == -95e3
    assert p["motor_max_mtr_tq_lim"].shape == (10, 3)  # [3 x 10]' transposed
    assert p["eg_loss"].tolist() == [0, -72, -75, -82, -145, -154, -154]
    s = reference("series")
    assert s["j5"] == s["engine_j"] == pytest.approx(0.13 * 9.80665, rel=1e-15)
    assert s["SEISHI_masatu_tq"] == pytest.approx(96 * 9.80665 * 0.47 * 1.1, rel=1e-12)  # 486.7236528
    assert s["Gen2Eg_ratio"] == s["gen_gear_ratio"] == 2.23
    assert s["motor_j"] == 0.07


def test_errata_are_applied():
    p, s = reference("parallel"), reference("series")
    assert p["tq_t_t"].shape == (11,) and p["tq_y_y"].shape == (11,)  # P3
    assert p["tce1"] == 0.005  # P5
    assert s["reduction_gear_ratio"] == 6.2  # S1: 37.82 = 6.2 * 6.1 in Attached Sheet 4
    assert s["initial_capa_capacity"] == 93.0  # S2
    assert s["cap_max_vol"] == 330.0 and s["cap_max_vol_ch"] == 350.0  # S4
    assert np.all(s["motor_tq_reduction"] <= 0)  # S5: layer 3 negative like layers 1-2
    assert np.array_equal(s["motor_tq_reduction"][:, :, 2], s["motor_tq_reduction"][:, :, 0])
    assert s["gen_elepower_reduction"].shape == (11, 11, 3)  # S6
    assert np.array_equal(s["gen_elepower_reduction"][:, :, 1], s["gen_elepower_reduction"][:, :, 0])
    assert s["acc_rev_map"].shape == s["idle_rev_map"].shape == (5, 6)  # S7
    assert s["fuel_consumption"].shape == (7, 9)  # S8
    assert s["gen_tq_reduction"][10, 5, 0] == -11.0  # kept as printed (see ERRATA.md)


def test_errata_file_lists_every_correction():
    text = (REFERENCE_DIR / "ERRATA.md").read_text()
    ids = re.findall(r"^\| ([PS]\d+) \|", text, flags=re.M)
    assert ids == [f"P{k}" for k in range(1, 7)] + [f"S{k}" for k in range(1, 12)]


def test_reference_checks_from_the_errata_hold():
    """ERRATA.md 'Checks that hold': 3.00 A standstill current = 1.0 A + 2.0 A accessories."""
    s = reference("series")
    from hdhils.maps import Table
    a1 = Table.from_parameters(s, "curr_accessory1")(310.0)
    a2 = Table.from_parameters(s, "curr_accessory2")(310.0)
    assert a1 + a2 == 3.0
    p = reference("parallel")
    assert p["tm_gear_ratio"] * p["mo_gear_ratio"] == pytest.approx(2.88)


def test_group_views_are_read_only():
    ps = reference("parallel")
    assert ps.engine.eg_tq_map is ps["eg_tq_map"]
    assert "eg_tq_map" in list(ps.engine)
    with pytest.raises(AttributeError):
        ps.engine.eg_tq_map = 1
    with pytest.raises(ValueError):
        ps["eg_tq_map"][0, 0] = 1.0
    with pytest.raises(AttributeError):
        ps.engine.no_such_parameter


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_toml_round_trip_is_exact(tmp_path, model):
    ps = reference(model)
    path = tmp_path / "v.toml"
    path.write_text(dumps_toml(ps))
    back = load_toml(path)
    assert back.diff(ps) == [] and back.source == ps.source
    assert isinstance(back["ECU"], int) and isinstance(back["ms"], float)


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_export_m_reimports_identically(tmp_path, model):
    ps = reference(model)
    for stem, text in dumps_m(ps).items():
        (tmp_path / f"{stem}.m").write_text(text)
    set_file = "set_parame_p.m" if model == "parallel" else "set_parame_s.m"
    back, notes = import_m(tmp_path / set_file)
    assert back.diff(ps) == [] and notes == []


def test_json_dump_has_every_parameter_as_nested_lists():
    ps = reference("series")
    doc = json.loads(json.dumps(ps.to_jsonable()))
    assert set(doc) == set(SCHEMAS["series"])
    assert np.array_equal(np.array(doc["gen_tq_drive"]), ps["gen_tq_drive"])


def test_diff_names_what_differs(tmp_path, reference_toml_text):
    text = reference_toml_text("parallel").replace("ms = 6000.0", "ms = 6500.0")
    path = tmp_path / "v.toml"
    path.write_text(text)
    assert load_toml(path).diff(reference("parallel")) == ["ms: 6500.0 != 6000.0"]


# --------------------------------------------------------------------------- bad input
def _problems(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValidationError) as e:
        load_toml(path)
    return [str(p) for p in e.value.problems]


def _line_of(text, needle):
    return next(i for i, line in enumerate(text.splitlines(), 1) if line.startswith(needle))


@pytest.mark.parametrize("old, new, key, words", [
    ("ms = 6000.0", "ms = -5.0", "ms", "expected > 0 [kg], found -5"),
    ("diff_efficiency = 0.95", "diff_efficiency = 1.2", "diff_efficiency", "expected in (0, 1]"),
    ("initial_batt_capacity = 60.0", "initial_batt_capacity = 120.0", "initial_batt_capacity",
     "expected in [0, 100] [%], found 120"),
    ("ms = 6000.0", "ms = nan", "ms", "expected a finite number, found nan"),
    ("rd = 0.4", "rd = inf", "rd", "expected a finite number"),
    ("ms = 6000.0", 'ms = "6000"', "ms", "expected a number, found a string ('6000')"),
    ("cylinder = 4", "cylinder = 4.5", "cylinder", "expected a whole number, found 4.5"),
    ("ECU = 0", "ECU = 2", "ECU", "expected one of 0, 1"),
    ("eg_tq = [0.0, 10.0, 20.0", "eg_tq = [0.0, 20.0, 10.0", "eg_tq",
     "axis must be strictly increasing, but point 3 (10) does not exceed point 2 (20)"),
    ("eg_max_trq = [0.1, 380.0", "eg_max_trq = [380.0", "eg_max_trq",
     "shape (6,) does not match its axes eg_rev (7), expected (7,)"),
    ("ms = 6000.0", "ms = [6000.0, 1.0]", "ms", "expected a number, found an array of shape (2,)"),
    ("iil_eg_rev_acc = 7", "iil_eg_rev_acc = 6", "iil_eg_rev_acc", "must equal the number of points of eg_rev_acc"),
    ("eg_tq_lim_rate = [0.0, 1.0]", "eg_tq_lim_rate = [0.0, nan]", "eg_tq_lim_rate", "expected a finite number"),
])
def test_each_bad_value_gets_one_message_with_line_and_expectation(tmp_path, reference_toml_text, old, new, key,
                                                                   words):
    text = reference_toml_text("parallel")
    assert text.count(old) == 1
    text = text.replace(old, new)
    problems = _problems(tmp_path, text)
    assert len(problems) == 1, problems
    line = _line_of(text, key + " =")
    assert problems[0].startswith(f"{tmp_path / 'bad.toml'}:{line}: {key}: "), problems[0]
    assert words in problems[0]


def test_ragged_matrix_rows(tmp_path, reference_toml_text):
    text = reference_toml_text("parallel")
    old = "    [0.0, 0.0, 3.0, 40.0, 78.0, 116.0, 153.0, 191.0, 228.0, 266.0, 304.0],\n"
    i = text.index("eg_tq_map = ")
    j = text.index(old, i)
    text = text[:j] + old.replace(" 304.0]", "]") + text[j + len(old):]
    (p,) = _problems(tmp_path, text)
    assert f":{_line_of(text, 'eg_tq_map =')}: eg_tq_map: ragged array: element [1] has shape (10,)" in p


def test_missing_unknown_misspelt_and_misplaced_keys(tmp_path, reference_toml_text):
    text = reference_toml_text("parallel")
    text = text.replace("rd = 0.4", "rd_m = 0.4")  # misspelt: rd is then missing too
    text = text.replace("cf5 = 0.0", "cf5 = 0.0\ngen_rpm = [0.0, 1.0]")  # a series parameter
    text = text.replace("\n[engine]\n", "\n[engine]\nms2 = 1.0\n")
    text = text.replace("nf = 4.9", "")  # removed from [driveline] ...
    text = text.replace("\n[engine]\n", "\n[engine]\nnf = 4.9\n")  # ... and put in [engine]
    problems = _problems(tmp_path, text)
    joined = "\n".join(problems)
    assert "rd_m: unknown parameter for the parallel model (did you mean 'rd'?)" in joined
    assert "gen_rpm: unknown parameter for the parallel model (it is a parameter of the series model)" in joined
    assert "ms2: unknown parameter for the parallel model (did you mean 'ms'?)" in joined
    assert "engine.nf: belongs in [driveline]" in joined
    assert "rd: missing required parameter [vehicle] (tyre radius, m)" in joined
    assert len(problems) == 6, problems  # nf is reported misplaced and then missing


@pytest.mark.parametrize("text, words", [
    ("[meta]\nmodel = 'hybrid'\n", "meta.model: expected one of 'parallel', 'series', found 'hybrid'"),
    ("[vehicle]\nms = 1.0\n", "meta.model: expected one of"),
    ("[meta]\nmodel = 'series'\nms = 1\n[brakes]\nx = 1\n", "[brakes]: unknown table; expected one of"),
])
def test_structure_errors(tmp_path, text, words):
    assert any(words in p for p in _problems(tmp_path, text))


def test_toml_syntax_error_names_line(tmp_path):
    from hdhils.errors import HdhilsError
    path = tmp_path / "bad.toml"
    path.write_text("[meta]\nmodel = 'parallel'\nms = = 3\n")
    with pytest.raises(HdhilsError, match=r"bad.toml: not valid TOML: .*line 3"):
        load_toml(path)


def test_top_level_parameter_is_pointed_to_its_table(tmp_path, reference_toml_text):
    text = "ms = 1.0\n" + reference_toml_text("parallel").replace("ms = 6000.0", "")
    problems = _problems(tmp_path, text)
    assert f"{tmp_path / 'bad.toml'}:1: ms: must be inside a component table (put it under [vehicle])" in problems


# --------------------------------------------------------------------------- bad .m input
def _sheet_copy(tmp_path, model="series"):
    suffix = "s" if model == "series" else "p"
    for f in MATLAB_FIXTURES.glob(f"*_{suffix}.m"):
        shutil.copy(f, tmp_path / f.name)
    return tmp_path / f"set_parame_{suffix}.m", tmp_path / f"map_para_{suffix}.m"


def test_m_file_as_printed_cap_max_vol_twice_means_a_missing_parameter(tmp_path):
    set_file, _ = _sheet_copy(tmp_path)
    set_file.write_text(set_file.read_text().replace("cap_max_vol_ch = 350.0;", "cap_max_vol = 350.0;"))
    with pytest.raises(ValidationError) as e:
        import_m(set_file)
    assert [str(p) for p in e.value.problems] == [
        f"{set_file}: cap_max_vol_ch: missing required parameter [capacitor] "
        "(capacitor maximum voltage while charging, V)"]


def test_m_file_validation_names_the_assignment_line(tmp_path):
    set_file, map_file = _sheet_copy(tmp_path)
    text = map_file.read_text().replace("motor_vol = [300 310 320];", "motor_vol = [300 320 310];")
    map_file.write_text(text)
    with pytest.raises(ValidationError) as e:
        import_m(set_file)
    line = _line_of(text, "motor_vol =")
    (p,) = e.value.problems
    assert str(p).startswith(f"{map_file}:{line}: motor_vol: axis must be strictly increasing")


def test_m_file_unknown_variable_and_alias_conflict(tmp_path):
    set_file, _ = _sheet_copy(tmp_path, "parallel")
    text = set_file.read_text().replace("Ic = Cd*A/g;", "Ic = Cd*A/g;\nla = 36;\nrollmass = 3;")
    set_file.write_text(text)
    with pytest.raises(ValidationError) as e:
        import_m(set_file)
    messages = [str(p) for p in e.value.problems]
    assert any("Ia: both 'Ia' and 'la' are assigned" in m for m in messages)
    assert any(f"{set_file}:{_line_of(text, 'rollmass')}: rollmass: unknown parameter" in m for m in messages)


def test_m_file_map_slice_of_the_wrong_shape_is_a_syntax_level_error(tmp_path):
    from hdhils.params.matlab import MatlabError
    set_file, map_file = _sheet_copy(tmp_path)
    text = map_file.read_text()
    # Attached Sheet 2 as printed: acc_rev_map(1:5,1:6) given 6 rows of 5
    i = text.index("acc_rev_map(1:5,1:6) = [")
    j = text.index("];", i)
    text = text[:i] + "acc_rev_map(1:5,1:6) = [\n" + ",\n".join(["0 0 0 0 0"] * 6) + text[j:]
    map_file.write_text(text)
    with pytest.raises(MatlabError, match=r"map_para_s.m:\d+: acc_rev_map: the indexed region is 5x6 but the value "
                                          r"is 6x5"):
        import_m(set_file)


def test_load_dispatches_by_name_and_suffix(tmp_path):
    from hdhils.errors import HdhilsError
    assert load("series") is reference("series")
    assert load(MATLAB_FIXTURES / "set_parame_s.m").diff(reference("series")) == []
    with pytest.raises(HdhilsError, match="no such file"):
        load(tmp_path / "nope.toml")
    (tmp_path / "x.csv").write_text("a")
    with pytest.raises(HdhilsError, match="expected a .toml or .m parameter file"):
        load(tmp_path / "x.csv")


def test_load_refuses_a_set_of_the_other_model():
    from hdhils.errors import HdhilsError
    with pytest.raises(HdhilsError, match="is a parallel parameter set, not series"):
        load("parallel", "series")
