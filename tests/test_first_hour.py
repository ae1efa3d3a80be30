"""What a new user meets first: every careless input a clear one-line error with exit 1 and
nothing written, outputs checked before the work, tools that chain (the first-hour issue)."""
import json
import os
from pathlib import Path

import numpy as np
import pytest

from hdhils.cli import main
from hdhils.fileio import write_files_atomically


def run(*args, cwd=None):
    """``hdhils ARGS`` in this process: (exit code, stdout, stderr)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        if cwd:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as e:  # argparse
                code = e.code
    finally:
        os.chdir(old)
    return code, out.getvalue(), err.getvalue()


def assert_user_error(result, *words):
    code, _, err = result
    assert code == 1, result
    assert "Traceback" not in err and "hdhils: error: " in err, err
    for w in words:
        assert w in err, err


@pytest.fixture
def binary(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(bytes(range(256)) * 4)
    return path


@pytest.mark.parametrize("args", [
    ["simulate", "parallel", "--cycle", "{f}", "-o", "out.csv"],
    ["fuel-economy", "--intercity", "{f}"],
    ["hermite", "{f}", "--x", "a", "--y", "b", "--z", "c", "--x-grid", "1,2", "--y-grid", "1,2", "-o", "t.csv"],
    ["components", "battery", "{f}", "--capacity-ah", "6", "--hour-rate", "3", "--chemistry", "nimh",
     "--v-min", "9", "--v-max", "13", "-o", "b.toml"],
    ["fuel-calc", "{f}", "parallel"],
    ["check", "parallel", "--results", "{f}"],
    ["params", "validate", "{t}"],
])
def test_a_binary_file_is_named_with_what_was_expected(binary, tmp_path, args):
    toml = tmp_path / "binary.toml"
    toml.write_bytes(binary.read_bytes())
    result = run(*[a.format(f=binary, t=toml) for a in args], cwd=tmp_path)
    assert_user_error(result, "in UTF-8, found binary data")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["binary.csv", "binary.toml"]  # nothing written


def test_a_latin1_file_names_its_line(tmp_path):
    path = tmp_path / "cycle.csv"
    path.write_bytes("time_s,speed_kmh\n0,0\n1,1 \xe9\n".encode("latin-1"))
    assert_user_error(run("simulate", "parallel", "--cycle", path, "-o", tmp_path / "o.csv"),
                      "cycle.csv:3: expected CSV text in UTF-8, found byte 0xe9")


def test_a_parquet_file_that_is_not_one(tmp_path):
    path = tmp_path / "run.parquet"
    path.write_text("time_s,x\n0,1\n")
    assert_user_error(run("fuel-calc", path, "parallel"), "run.parquet: expected a Parquet file")


@pytest.mark.parametrize("option, value, expected", [
    (["fuel-economy", "--lhv"], "0", "argument --lhv: expected a number > 0, found '0'"),
    (["fuel-economy", "--nominal-voltage"], "-5", "argument --nominal-voltage: expected a number > 0"),
    (["fuel-economy", "--density"], "-1", "argument --density: expected a number > 0"),
    (["fuel-economy", "--jobs"], "0", "argument --jobs: expected a whole number >= 1"),
    (["fuel-economy", "--intercity-ratio"], "120", "expected a number >= 0 and <= 100"),
    (["simulate", "parallel", "--cycle", "je05", "-o", "x.csv", "--log-rate"], "0", "argument --log-rate"),
    (["simulate", "parallel", "--cycle", "je05", "-o", "x.csv", "--soc"], "nan", "expected a number >= 0"),
    (["components", "motor", "m.csv", "-o", "m.toml", "--max-speed-rpm"], "inf", "expected a number > 0"),
    (["components", "engine", "--torque", "t.csv", "-o", "e.toml", "--idle-rpm", "600", "--gear-efficiency"], "1.5",
     "argument --gear-efficiency: expected a number > 0 and <= 1"),
])
def test_every_numeric_option_is_checked_when_read(tmp_path, option, value, expected):
    assert_user_error(run(*option, value, cwd=tmp_path), expected)
    assert list(tmp_path.iterdir()) == []


def test_usage_errors_exit_1_like_other_user_errors():
    assert_user_error(run("simulate", "parallel"), "the following arguments are required: -o/--output")
    assert_user_error(run("simulate", "parallel", "--cycle", "je05", "-o", "x.csv", "--no-such-option"),
                      "unrecognized arguments")
    # named by the command, not "hdhils: unrecognized arguments", with the option nearest
    assert_user_error(run("fuel-economy", "--jsn", "x.json"),
                      "hdhils: error: fuel-economy: unrecognized arguments: --jsn (did you mean --json?)",
                      "hdhils fuel-economy --help")


def test_the_battery_limits_the_wrong_way_round_name_the_options(tmp_path):
    assert_user_error(run("components", "battery", tmp_path / "pulses.csv", "--capacity-ah", "6", "--hour-rate", "3",
                          "--chemistry", "nimh", "--v-min", "13", "--v-max", "9", "-o", tmp_path / "b.toml"),
                      "--v-min 13 V, --v-max 9 V: expected the lower limit of the discharging voltage below")


def test_hil_refuses_a_frame_the_log_cannot_use_before_the_work(tmp_path):
    assert_user_error(run("hil", "--cycle", "je05", "--with-emulator", "--frame-ms", "3", "-o", tmp_path / "h.mf4"),
                      "--frame-ms: expected a frame that divides the log's 100 ms (10 Hz), found 3")
    assert list(tmp_path.iterdir()) == []


def test_a_truncated_mdf4_record_is_one_line(short_run, tmp_path):
    """An MDF4 record cut short (a copy that did not finish): one line naming the file, for every
    command that reads records, not asammdf's traceback (nor its complaint when the half-read file
    is collected)."""
    data = (short_run[0] / "run.mf4").read_bytes()
    for name, cut in (("half.mf4", len(data) // 2), ("tail.mf4", len(data) - 2000)):
        (tmp_path / name).write_bytes(data[:cut])
        for args in (["convert", name, "-o", "x.csv"], ["check", "parallel", "--results", name],
                     ["fuel-calc", name, "parallel"]):
            code, _, err = run(*args, cwd=tmp_path)
            assert code == 1 and err.count("\n") == 1 and "Exception ignored" not in err, err
            assert err.startswith(f"hdhils: error: {name}: expected an ASAM MDF file, whole; cannot read"), err
            assert "truncated or damaged?" in err


def test_an_output_folder_that_takes_no_file_is_refused_before_the_work(tmp_path, monkeypatch):
    """A folder the user cannot write in (its permissions, a read-only file system): refused before
    the work, naming the output and the folder, not a temporary file after it (as root, permissions
    do not stop a write: the file system's refusal is made here)."""
    import tempfile

    def refused(*args, dir=None, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "TemporaryFile", refused)
    monkeypatch.setattr("hdhils.sim.simulator", lambda model: pytest.fail("the run started"))
    assert_user_error(run("simulate", "parallel", "--cycle", "je05", "-o", tmp_path / "r.csv"),
                      f"{tmp_path / 'r.csv'}: cannot write in {tmp_path} (Permission denied)")


@pytest.mark.parametrize("args, expected", [
    (["simulate", "parallel", "--cycle", "je05", "-o", "missing/run.csv"], "missing/run.csv: the folder missing does not"),
    (["simulate", "parallel", "--cycle", "je05", "-o", "run.txt"], "expected a .csv, .parquet or .mf4 output file"),
    (["fuel-economy", "--json", "missing/fe.json"], "the folder missing does not exist"),
    (["fuel-economy", "--report", "a_file"], "a_file: is a file; expected an output folder"),
    (["fuel-economy", "--report", "missing/report"], "the folder missing does not exist (an output folder is made"),
    (["check", "parallel", "--mode", "sils", "--csv", "missing/c.csv"], "the folder missing does not exist"),
    (["params", "export-m", "parallel", "-o", "missing/m"], "the folder missing does not exist"),
    (["fuel-economy", "--json", "out", "--report", "out"], "out: given as --json and as --report"),
    (["hermite", "p.csv", "--x", "a", "--y", "b", "--z", "c", "--x-grid", "1", "--y-grid", "1", "-o", "missing/t.csv"],
     "the folder missing does not exist"),
])
def test_outputs_are_checked_before_the_work(tmp_path, args, expected):
    (tmp_path / "a_file").write_text("mine\n")
    assert_user_error(run(*args, cwd=tmp_path), expected)
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]  # no folder made, the file untouched
    assert (tmp_path / "a_file").read_text() == "mine\n"


def test_an_input_is_never_an_output(tmp_path):
    cycle = tmp_path / "mycyc.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n10,20\n20,0\n")
    assert_user_error(run("simulate", "parallel", "--cycle", "mycyc.csv", "-o", "./mycyc.csv", cwd=tmp_path),
                      "mycyc.csv: given as --cycle and as --output; an output must be a path of its own, not an "
                      "input or another output")
    assert cycle.read_text() == "time_s,speed_kmh\n0,0\n10,20\n20,0\n" and len(list(tmp_path.iterdir())) == 1


BATTERY = ["components", "battery", Path(__file__).parents[1] / "examples" / "components" / "battery.csv",
           "--capacity-ah", "6", "--hour-rate", "3", "--chemistry", "nimh", "--v-min", "9", "--v-max", "13"]


def test_a_report_goes_into_a_new_empty_or_earlier_report_folder(tmp_path):
    """--report onto a folder of the user's own files is refused before the work (its index.html
    would be lost); over an earlier hdhils report it is replaced, and the command says so."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "index.html").write_text("my page\n")
    (mine / "notes.txt").write_text("mine\n")
    assert_user_error(run(*BATTERY, "-o", tmp_path / "b.toml", "--report", mine),
                      f"{mine}: holds files that are not an hdhils report (notes.txt); give a new or empty folder")
    assert (mine / "index.html").read_text() == "my page\n" and not (tmp_path / "b.toml").exists()
    (mine / "notes.txt").unlink()
    (mine / "manifest.json").write_text('{"tool": "another"}\n')
    assert_user_error(run(*BATTERY, "-o", tmp_path / "b.toml", "--report", mine), "manifest.json (not hdhils's)")

    report = tmp_path / "report"
    code, out, _ = run(*BATTERY, "-o", tmp_path / "b.toml", "--report", report)
    assert code == 0 and "replaced" not in out
    first = (report / "index.html").read_text()
    code, out, _ = run(*BATTERY, "-o", tmp_path / "b2.toml", "--report", report)
    assert code == 0 and f"note: {report}: the report made there before replaced" in out, out
    assert (report / "index.html").read_text() == first.replace("b.toml", "b2.toml")
    assert sorted(p.name for p in report.iterdir()) == ["index.html", "manifest.json"]


def test_a_report_is_never_written_over_an_input(tmp_path):
    report = tmp_path / "report"
    report.mkdir()
    (report / "manifest.json").write_text('{"tool": "hdhils"}\n')
    assert_user_error(run("fuel-economy", "--operation-check", report / "manifest.json", "--report", report),
                      f"{report / 'manifest.json'}: given as --operation-check; the report in {report} would be "
                      "written over it")


@pytest.mark.parametrize("command", [["params", "show", "parallel"], ["signals", "series"], ["category", "T7"]])
def test_json_takes_a_file_or_stdout_as_every_command_does(tmp_path, command):
    code, text, _ = run(*command)
    code_file, text_file, _ = run(*command, "--json", tmp_path / "out.json")
    code_dash, dumped, _ = run(*command, "--json", "-")
    assert code == code_file == code_dash == 0
    assert text_file == text  # the file beside the text, as a procedure's --json
    assert json.loads(dumped) == json.loads((tmp_path / "out.json").read_text())
    assert_user_error(run(*command, "--json", tmp_path / "missing" / "out.json"), "the folder")


def test_parquet_without_pyarrow_is_refused_before_the_run(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_pyarrow(name, *a, **k):
        if name.startswith("pyarrow"):
            raise ImportError(name)
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    monkeypatch.setattr("hdhils.sim.simulator", lambda model: pytest.fail("the run started"))
    assert_user_error(run("simulate", "parallel", "--cycle", "je05", "-o", tmp_path / "r.parquet"),
                      "writing .parquet needs pyarrow")


def test_export_m_makes_its_folder_one_level_deep(tmp_path):
    code, out, _ = run("params", "export-m", "parallel", "-o", tmp_path / "m")
    assert code == 0 and sorted(p.name for p in (tmp_path / "m").iterdir()) == ["map_para_p.m", "set_parame_p.m"]


def test_a_write_that_fails_leaves_no_folder(tmp_path):
    from hdhils.errors import HdhilsError

    with pytest.raises(HdhilsError, match="the folder"):
        write_files_atomically({tmp_path / "report" / "index.html": "x", tmp_path / "nowhere" / "y.json": "y"},
                               [tmp_path / "report"])
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A parallel run of JE05's first 120 s by simulate, as CSV, Parquet and MDF4."""
    from hdhils.cycles import load_cycle

    folder = tmp_path_factory.mktemp("run")
    cycle = load_cycle("je05")
    keep = cycle.time_s <= 120.0
    lines = ["time_s,speed_kmh"] + [f"{t:g},{v:g}" for t, v in zip(cycle.time_s[keep], cycle.speed_kmh[keep])]
    (folder / "start.csv").write_text("\n".join(lines) + "\n")
    for name in ("run.csv", "run.parquet", "run.mf4"):
        code, out, err = run("simulate", "parallel", "--cycle", folder / "start.csv", "-o", folder / name)
        assert code == 0, err
    return folder, out


def test_simulate_as_the_procedure_runs_a_mode_gives_its_figure(tmp_path):
    """One way to the procedure's figure from simulate: --category (the category's test mass, road
    load and driveline, as fuel-economy runs the vehicle) and --soc the mode's SOC0 (40 % for the
    city mode of the embedded vehicle), then fuel-calc: the city mode's km/L, 6.665 (its pinned
    figure, tests/test_fuel_economy.py; rel 1e-3 as there)."""
    code, out, err = run("simulate", "parallel", "--cycle", "je05", "--category", "T5", "--soc", "40", "-o",
                         tmp_path / "city.csv")
    assert code == 0, err
    assert "the vehicle as Ch.3 §3-2 runs it: category T5, test mass 5735.5 kg" in out
    code, out, err = run("fuel-calc", tmp_path / "city.csv", "parallel", "--json", "-")
    assert code == 0, err
    assert json.loads(out)["km_per_l"] == pytest.approx(6.665, rel=1e-3)


def test_simulate_labels_its_fuel_figure(short_run):
    _, out = short_run
    assert "(the engine model's flow; the procedure's figure: hdhils fuel-calc)" in out


@pytest.mark.parametrize("name", ["run.csv", "run.parquet"])
def test_fuel_calc_reads_what_simulate_writes(short_run, name):
    folder, _ = short_run
    code, out, err = run("fuel-calc", folder / name, "parallel", "--json", "-")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["points"] == 1201 and doc["fuel_l"] > 0 and doc["km_per_l"] > 0
    assert doc["method"].startswith("the fuel efficiency calculation-assisting program (Ch.1 §2)")


def test_the_two_formats_give_the_same_fuel_figure(short_run):
    folder, _ = short_run
    docs = [json.loads(run("fuel-calc", folder / n, "parallel", "--json", "-")[1]) for n in ("run.csv", "run.parquet")]
    # the CSV holds 6 significant digits, the Parquet file the floats: the figures agree to that
    assert docs[0]["fuel_l"] == pytest.approx(docs[1]["fuel_l"], rel=1e-5)


def test_fuel_calc_without_a_speed_says_the_distance_is_unknown(short_run, tmp_path):
    folder, _ = short_run
    text = (folder / "run.csv").read_text().splitlines()
    header = text[0].split(",")
    keep = [i for i, h in enumerate(header) if h not in ("Speed_Out", "Vehicle_Speed")]
    (tmp_path / "nospeed.csv").write_text("\n".join(",".join(row.split(",")[i] for i in keep) for row in text) + "\n")
    code, out, _ = run("fuel-calc", tmp_path / "nospeed.csv", "parallel", "--json", "-")
    doc = json.loads(out)
    assert code == 0 and doc["km_per_l"] is None and doc["distance_km"] is None and doc["fuel_l"] > 0
    code, out, _ = run("fuel-calc", tmp_path / "nospeed.csv", "parallel")
    assert "km_per_l             unknown: the run has no vehicle speed column" in out


def test_check_reads_a_run_of_hdhils_as_it_is(short_run):
    """simulate writes Speed_Out, the sheet's column is 'Speed Out': both are accepted."""
    folder, _ = short_run
    from hdhils.procedures.operation_check import ITEMS, read_results

    time_s, channels = read_results(folder / "run.csv", "parallel")
    assert all(col in channels for col in ITEMS["parallel"].values())
    assert np.array_equal(channels["Speed Out"], channels["Speed_Out"])
    # JE05's start is not a run of Sheet 3's speed pattern: refused with that reason (it failed every item)
    assert_user_error(run("check", "parallel", "--results", folder / "run.parquet"),
                      f"{folder / 'run.parquet'}: the vehicle speed does not follow the sheet's trace over its 0.1 .. 45 s (r² 0.011, "
                      "below 0.9)",
                      "hdhils check parallel --mode sils runs it")


def test_check_takes_a_simulate_run_of_the_sheets_speed_and_says_where_it_compared(tmp_path):
    from hdhils.procedures.reference_results import reference_results

    ref = reference_results("parallel")
    lines = ["time_s,speed_kmh"] + [f"{t:.1f},{v:.4f}" for t, v in zip(ref.time_s, ref["Speed Out"])]
    (tmp_path / "sheet3.csv").write_text("\n".join(lines) + "\n")
    code, _, err = run("simulate", "parallel", "--cycle", tmp_path / "sheet3.csv", "-o", tmp_path / "run.mf4")
    assert code == 0, err
    code, out, err = run("check", "parallel", "--results", tmp_path / "run.mf4")
    assert code == 3, err  # hdhils's model does not pass Table 1 (docs/parallel_model_notes.md)
    assert f"compared at Attached Sheet 3's {ref.time_s.size} rows, {ref.time_s[0]:g} to {ref.time_s[-1]:g} s" in out


class _Stream:
    def __init__(self, terminal):
        self.terminal, self.text = terminal, ""

    def isatty(self):
        return self.terminal

    def write(self, text):
        self.text += text

    def flush(self):
        pass


def test_progress_says_one_line_per_stage_off_a_terminal():
    from hdhils.progress import Progress

    log = _Stream(False)
    progress = Progress(log)
    for f in (0.1, 0.5, 1.0):
        progress.update("simulating je05", "", f"je05: {f * 100:3.0f} %")
    with progress.stage("writing"):
        pass
    assert log.text == "hdhils: simulating je05\nhdhils: writing\n"


def test_progress_gives_a_runs_time_left_from_its_pace(monkeypatch):
    """A run 25 % done 30 s after it was first seen has 90 s left; none is said before a second
    has gone by (no pace yet), and minutes from two on."""
    import time

    from hdhils.progress import Progress

    clock = [1000.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    progress = Progress(_Stream(True))
    assert progress.time_left("city-0", 0.0) == ""
    clock[0] += 30.0
    assert progress.time_left("city-0", 0.25) == ", 90 s left"
    clock[0] += 570.0  # 600 s in, 50 % done
    assert progress.time_left("city-0", 0.5) == ", 10 min left"


def test_progress_off_a_terminal_says_the_status_once_a_minute(monkeypatch):
    """A log of a long run (a real-time HIL run is half an hour) shows its time left: off a
    terminal the status again once HEARTBEAT_S (60 s) has gone by since the last line, not more."""
    import time

    from hdhils.progress import HEARTBEAT_S, Progress

    clock = [1000.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    log = _Stream(False)
    progress = Progress(log)
    progress.update("city mode: SOC search run 1", "city", "city run 1   0 %")
    clock[0] += HEARTBEAT_S - 1.0
    progress.update("city mode: SOC search run 1", "city", "city run 1  10 %")
    assert log.text == "hdhils: city mode: SOC search run 1\n"
    clock[0] += 1.0
    progress.update("city mode: SOC search run 1", "city", "city run 1  11 %")
    progress.update("city mode: SOC search run 1", "city", "city run 1  12 %")
    assert log.text == "hdhils: city mode: SOC search run 1\nhdhils: city run 1  11 %\n"


def test_the_soc_search_display_says_the_least_time_the_modes_not_begun_take(monkeypatch):
    """Modes run one after another (HIL runs): the city run 25 % done after 300 s has 15 min left,
    and the intercity and urban modes (1000 s of cycle between them, as much as the city's) at least
    one run each at its pace, 20 min."""
    import time

    from hdhils.cli.fuel import SocSearchDisplay

    clock = [1000.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    show = SocSearchDisplay()
    show.progress.stream = screen = _Stream(True)
    show.progress.terminal = True
    show.plan({"city": 1000.0, "intercity": 500.0, "urban": 500.0})
    show("city", 0, 0.0)
    clock[0] += 300.0
    show("city", 0, 0.25)
    assert screen.text.endswith("city run 1  25 %, 15 min left; then intercity, urban: 20 min at least   ")
    show("intercity", 0, 0.0)
    clock[0] += 10.0
    show("intercity", 0, 0.5)
    assert screen.text.endswith("\r  intercity run 1  50 %, 10 s left; then urban: 20 s at least   ")  # city's gone


@pytest.mark.parametrize("command, runs", [
    (["check", "series", "--mode", "sils"], ["the sheet's run"]),
    (["verify", "--one-heap", "{ex}/one_heap.csv", "--full", "{ex}/full.csv"], ["one heap", "entire JE05"]),
])
def test_check_and_verify_show_their_runs_share(monkeypatch, command, runs):
    """Progress on every command that can take over 5 s (an FMU's run, a cold compile): the runs of
    check and verify give their share done (every update shown here: no minute between lines)."""
    import re

    monkeypatch.setattr("hdhils.progress.HEARTBEAT_S", 0.0)
    examples = Path(__file__).parents[1] / "examples" / "verification"
    code, _, err = run(*(a.replace("{ex}", str(examples)) for a in command))
    assert code in (0, 3) and "Traceback" not in err, err
    for name in runs:
        shares = [int(s) for s in re.findall(rf"{name} +(\d+) %", err)]
        assert shares and shares[-1] == 100 and shares == sorted(shares), (name, err[:2000])


def test_progress_updates_one_line_on_a_terminal():
    from hdhils.progress import Progress

    screen = _Stream(True)
    progress = Progress(screen)
    progress.update("city", "city", "city run 1  50 %")
    progress.update("urban", "urban", "urban run 1  10 %")
    assert "\n" not in screen.text and screen.text.endswith("city run 1  50 %, urban run 1  10 %   ")
    progress.clear()
    assert screen.text.endswith("\r" + " " * 79 + "\r")


def test_a_compile_is_announced_once():
    from numba import njit

    import hdhils.kernel  # noqa: F401  the listener comes with the first compiled module
    from hdhils import _numba_cache

    said = []
    _numba_cache.announce_compiles(said.append)

    @njit
    def fresh(a):  # not cached: compiled here
        return a + 1

    fresh(1)
    fresh(1.5)  # a second compile in the process says nothing more
    assert said == [_numba_cache.COMPILING]


def test_a_command_that_compiles_nothing_does_not_import_numba():
    import subprocess
    import sys

    code = "import sys; from hdhils.cli import main; main(['params', 'show', 'parallel']); print('numba' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip().endswith("False")
