"""Dot-sequential driver commands in place of the driver model (Ch.1 §5): the pedals' full scales
by hand, runs of both models, the gear and clutch from the file, and bad files."""
import numpy as np
import pytest

from hdhils.control.pedals import load_driver_commands
from hdhils.params import reference
from hdhils.sim import drive
from test_cli import assert_user_error, hdhils

G = 9.80665


def _commands(path, rows, header="time_s,accelerator_pct,brake_pct"):
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:g}" for v in r) for r in rows) + "\n")
    return path


def _launch_and_brake(path, extra=lambda t: ()):
    """30 % accelerator from 1 s to 10 s, 20 % brake from 12 s to 20 s, 25 s in all."""
    return _commands(path, [(t, 30 if 1 <= t <= 10 else 0, 20 if 12 <= t <= 20 else 0, *extra(t)) for t in range(26)],
                     "time_s,accelerator_pct,brake_pct" + ("" if not extra(0) else ",shift_p,clutch_pct"))


def test_parallel_pedals_ask_for_their_share_of_the_full_scales(tmp_path):
    ps = reference("parallel")
    run = drive("parallel", ps, load_driver_commands(_launch_and_brake(tmp_path / "c.csv"), "parallel"))
    c = run.channels
    # accelerator 100 %: (the engine's 630 Nm + the motor's 200 Nm x 2.88 x 0.9) in 2nd (4.0 x 4.9),
    # x 0.95 x 0.95, at rd 0.4 m; brake 100 %: ms g = 6000 x 9.80665 N
    full_drive = (630.0 + 200.0 * 2.88 * 0.9) * 19.6 * 0.95 * 0.95 / 0.4
    assert c["driver_force_N"][50] == pytest.approx(0.3 * full_drive, rel=1e-12)  # 5 s
    assert c["driver_force_N"][160] == pytest.approx(-0.2 * 6000.0 * G, rel=1e-12)  # 16 s
    speed = c["Speed_Out"]
    assert speed[100] > 30.0 and speed[-1] == 0.0 and speed[200] == 0.0  # stopped by the brake within 8 s
    assert "v_ref_kmh" not in c


def test_series_pedals_and_the_cli(tmp_path):
    ps = reference("series")
    commands = _launch_and_brake(tmp_path / "c.csv")
    run = drive("series", ps, load_driver_commands(commands, "series"))
    # one motor's 430 Nm through 6.2 x 6.1 with 0.95 x 0.95 at rd 0.47 m
    full_drive = 430.0 * 6.2 * 6.1 * 0.95 * 0.95 / 0.47
    assert run.channels["driver_force_N"][50] == pytest.approx(0.3 * full_drive, rel=1e-12)
    out = tmp_path / "run.csv"
    r = hdhils("simulate", "series", "--driver-file", commands, "-o", out)
    assert r.returncode == 0, r.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert len(data) == 251 and data["Vehicle_Speed"][100] > 30.0


def test_gear_and_clutch_from_the_file(tmp_path):
    """3rd gear and the clutch open throughout: the motor drives alone, the ECU's shifts and clutch
    are overridden."""
    path = _launch_and_brake(tmp_path / "c.csv", extra=lambda t: (3, 0))
    c = drive("parallel", reference("parallel"), load_driver_commands(path, "parallel", reference("parallel")["shift_p"])
              ).channels
    assert np.all(c["shift_p"] == 3.0) and np.all(c["CL_q_1"] == 0.0) and np.all(c["Eg_Fuka_Nm"] == 0.0)
    assert c["Speed_Out"][100] > 20.0


@pytest.mark.parametrize("rows, header, words", [
    ([(0, 10)], "time_s,accelerator_pct", ["missing column 'brake_pct'"]),
    ([(0, 10, 0), (1, 120, 0)], "time_s,accelerator_pct,brake_pct", [":3:", "'accelerator_pct'", "0-100 %", "120"]),
    ([(0, 10, 0), (1, 10, 0), (3, 0, 0)], "time_s,accelerator_pct,brake_pct", [":4:", "a gap"]),
    ([(0, 10, 0, 7), (1, 10, 0, 7)], "time_s,accelerator_pct,brake_pct,shift_p", [":2:", "gear position 7"]),
])
def test_bad_commands_files(tmp_path, rows, header, words):
    path = _commands(tmp_path / "bad.csv", rows, header)
    out = tmp_path / "run.csv"
    assert_user_error(hdhils("simulate", "parallel", "--driver-file", path, "-o", out), *words)
    assert not out.exists()


def test_series_commands_take_no_gear(tmp_path):
    path = _commands(tmp_path / "c.csv", [(0, 10, 0, 2), (1, 10, 0, 2)], "time_s,accelerator_pct,brake_pct,shift_p")
    assert_user_error(hdhils("simulate", "series", "--driver-file", path, "-o", tmp_path / "r.csv"),
                      "column 'shift_p': the series model has no gears or clutch")
