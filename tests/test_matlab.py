"""The safe MATLAB reader: MATLAB's own semantics for the constructs the official files use."""
import numpy as np
import pytest

from hdhils.params.matlab import MatlabError, format_assignment, run_script


def run(tmp_path, text, name="set_x.m", **others):
    for stem, body in others.items():
        (tmp_path / f"{stem}.m").write_text(body)
    path = tmp_path / name
    path.write_text(text)
    return {k: b.value for k, b in run_script(path).variables.items()}


def test_scalars_arithmetic_and_precedence(tmp_path):
    v = run(tmp_path, "a = 2; b = -2^2; c = 2*-3; d = 10^(-15); e = 10^-3; f = 1/4*2; g = (1+2)*3; h = 40/22;\n")
    assert v["a"].shape == (1, 1)
    assert v["b"][0, 0] == -4.0  # unary minus binds looser than ^, as in MATLAB
    assert v["c"][0, 0] == -6.0
    assert v["d"][0, 0] == 1e-15
    assert v["e"][0, 0] == pytest.approx(1e-3)
    assert v["f"][0, 0] == 0.5  # left to right
    assert v["g"][0, 0] == 9.0
    assert v["h"][0, 0] == 40 / 22


def test_earlier_variables_evaluate_in_matlab_order(tmp_path):
    v = run(tmp_path, "ms = 6000; g = 9.80665; rd = 0.4; mu = 0.006;\nW = ms*g;\nIa = (mu*W)/g;\n"
                      "j1 = (ms+150)*rd*rd;\n")
    assert v["W"][0, 0] == 6000 * 9.80665
    assert v["Ia"][0, 0] == (0.006 * (6000 * 9.80665)) / 9.80665
    assert v["j1"][0, 0] == (6000 + 150) * 0.4 * 0.4


def test_matrix_element_separation_follows_matlab(tmp_path):
    v = run(tmp_path, "a = [1 -2];\nb = [1 - 2];\nc = [1 -2 + 3];\nd = [1, 2,3];\ne = [1 1/4 -5];\n"
                      "n1 = 4; f = [0 0 1/n1 1/n1];\n")
    assert v["a"].tolist() == [[1, -2]]
    assert v["b"].tolist() == [[-1]]
    assert v["c"].tolist() == [[1, 1]]
    assert v["d"].tolist() == [[1, 2, 3]]
    assert v["e"].tolist() == [[1, 0.25, -5]]
    assert v["f"].tolist() == [[0, 0, 0.25, 0.25]]


def test_rows_by_semicolon_newline_and_trailing_comma(tmp_path):
    v = run(tmp_path, "a = [1 2; 3 4];\nb = [\n1 2,\n3 4];\nc = [1 2\n\n3 4\n];\n")
    for name in "abc":
        assert v[name].tolist() == [[1, 2], [3, 4]]


def test_scaling_transpose_and_comments(tmp_path):
    v = run(tmp_path, "a = [1 2 3]*10^3; % kW to W\nb = [0 72]*(-1);\nc = [1 2 3;\n4 5 6]';\n"
                      "d = [1 1]*0.001;%comment right after\n")
    assert v["a"].tolist() == [[1000, 2000, 3000]]
    assert v["b"].tolist() == [[0, -72]]
    assert v["c"].shape == (3, 2) and v["c"][2, 1] == 6
    assert v["d"].tolist() == [[0.001, 0.001]]


def test_continuation_lines(tmp_path):
    v = run(tmp_path, "a = [1 2 ... the rest is a comment\n 3];\nb = 1 + ...\n 2;\n")
    assert v["a"].tolist() == [[1, 2, 3]]
    assert v["b"][0, 0] == 3


def test_slice_assignment_builds_3d_arrays(tmp_path):
    v = run(tmp_path, "m(1:2,1:3,1) = [1 2 3; 4 5 6];\nm(1:2,1:3,2) = [1 2 3; 4 5 6]*(-1);\n"
                      "r(1,1:4) = [1 2 3 4];\nk = 3; q(1:k) = [7 8 9];\nz(2,2) = 5;\n")
    assert v["m"].shape == (2, 3, 2)
    assert v["m"][1, 2, 0] == 6 and v["m"][1, 2, 1] == -6
    assert v["r"].tolist() == [[1, 2, 3, 4]]
    assert v["q"].tolist() == [[7, 8, 9]]
    assert v["z"].tolist() == [[0, 0], [0, 5]]  # grown with zeros as in MATLAB


def test_ranges(tmp_path):
    v = run(tmp_path, "a = 0:10:30;\nb = [0:2];\nc(1:3) = 1:3;\n")
    assert v["a"].tolist() == [[0, 10, 20, 30]]
    assert v["b"].tolist() == [[0, 1, 2]]
    assert v["c"].tolist() == [[1, 2, 3]]


def test_clear_and_map_file_beside_the_set_file(tmp_path):
    v = run(tmp_path, "old = 1;\nclear;\nmap_para_x;\nb = a + 1;\n", map_para_x="a = 41;\n")
    assert "old" not in v
    assert v["b"][0, 0] == 42


@pytest.mark.parametrize("text, line, words", [
    ("a = 1;\nb = 1a * 2;\n", 2, "'1a' is neither a number nor a name"),
    ("a = [1 2 3,\n4 5];\n", 2, "matrix row has 2 values, the first row has 3"),
    ("x(1:2,1:3) = [1 2; 3 4];\n", 1, "the indexed region is 2x3 but the value is 2x2"),
    ("a = 'text';\n", 1, "strings are not supported"),
    ("a = zeros(3);\n", 1, "function calls and indexing are not supported"),
    ("a = 1;\nif a\n", 2, "command syntax"),
    ("a = b;\n", 1, "'b' is not defined"),
    ("\n\nmissing_map;\n", 3, "missing_map.m was not found"),
    ("a = [1 2\n", 1, "matrix opened here is not closed"),
    ("a = 1 / 0;\n", 1, "not finite"),
    ("a = 1 $ 2;\n", 1, "unsupported character"),
    ("a = [1 2] * [3 4];\n", 1, "matrix product"),
])
def test_unknown_constructs_name_file_and_line(tmp_path, text, line, words):
    with pytest.raises(MatlabError) as e:
        run(tmp_path, text)
    assert e.value.line == line
    assert e.value.path.endswith("set_x.m")
    assert words in str(e.value)


def test_error_in_map_file_names_the_map_file(tmp_path):
    with pytest.raises(MatlabError) as e:
        run(tmp_path, "map_para_x;\n", map_para_x="a = 1;\nb = [1 2\n3];\n")
    assert e.value.path.endswith("map_para_x.m") and e.value.line == 3


def test_formatted_assignments_read_back_identically(tmp_path):
    rng = np.random.default_rng(1)
    values = {"s": 0.37000000000000005, "v": rng.normal(size=7), "m": rng.normal(size=(4, 5)) * 1e3,
              "t": rng.normal(size=(3, 4, 2)), "i": 4.0, "tiny": 1e-15, "neg": -2.5}
    text = "".join(format_assignment(k, v, "comment") for k, v in values.items())
    back = run(tmp_path, text)
    for k, v in values.items():
        got = back[k] if np.ndim(v) > 1 else back[k].reshape(np.shape(v))
        assert np.array_equal(got, v), k
