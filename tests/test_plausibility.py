"""Maps that convert more power than they take (hdhils.params.plausibility): warned, by hand."""
import numpy as np

from hdhils.params import reference
from hdhils.params.io import merge
from hdhils.params.paramset import RawValue
from hdhils.params.plausibility import conversion_warnings

PS = reference("parallel")


def physical_motor(drive_eff=0.9, regen_eff=0.9):
    """Sheet 1's motor torque maps with electric power maps of the given efficiencies [W]."""
    omega = np.asarray(PS["motor_speed"]) * 2 * np.pi / 60
    drive, regen = np.asarray(PS["motor_tq_drive"]), np.asarray(PS["motor_tq_reduction"])
    return {"motor_elepower_drive": drive * omega[:, None, None] / drive_eff,
            "motor_elepower_reduction": regen * omega[:, None, None] * regen_eff}


def with_maps(maps):
    ps, _ = merge(PS, {k: RawValue(v, "test") for k, v in maps.items()}, "test")
    return ps


def test_maps_below_unit_efficiency_give_no_warning():
    assert conversion_warnings(with_maps(physical_motor())) == []


def test_one_point_above_unit_efficiency_is_named():
    maps = physical_motor()
    # 3000 r/min (index 3), 50 % (index 5), 210 V (index 0): 90 Nm x 314.16 rad/s = 28.27 kW at the
    # shaft; an electric draw of 20 kW would be an efficiency of 1.414
    torque = PS["motor_tq_drive"][3, 5, 0]
    maps["motor_elepower_drive"][3, 5, 0] = 20000.0
    lines = conversion_warnings(with_maps(maps))
    shaft_kw = torque * 3000 * 2 * np.pi / 60 / 1000
    assert len(lines) == 1 and lines[0].startswith("motor_tq_drive / motor_elepower_drive (motor, driving): ")
    assert f"efficiency {shaft_kw / 20:.3f} > 1 at 3000 r/min, {torque:g} Nm (grid point (3, 5, 0))" in lines[0]
    assert f"{shaft_kw:.1f} kW out of 20.0 kW in, at 1 of " in lines[0]


def test_regeneration_counts_the_electric_power_as_the_output():
    lines = conversion_warnings(with_maps(physical_motor(regen_eff=1.25)))
    assert len(lines) == 1 and "(motor, regenerating): efficiency 1.250 > 1" in lines[0]


def test_the_reference_sets_regeneration_maps_give_more_than_they_take():
    """Attached Sheet 1's regeneration maps give more electric power than the shaft gives at every
    point: at 4000 r/min, -113 Nm (47.3 kW) 55 kW at a 90 % command, 95 kW at 100 %."""
    (line,) = conversion_warnings(PS)
    assert "(motor, regenerating): efficiency 2.007 > 1 at 4000 r/min, -113 Nm" in line
    assert "at 270 of 270 grid points" in line
    series = conversion_warnings(reference("series"))
    assert [w.split(" (")[0] for w in series] == ["motor_tq_drive / motor_elepower_drive",
                                                   "motor_tq_reduction / motor_elepower_reduction",
                                                   "gen_tq_drive / gen_elepower_drive",
                                                   "gen_tq_reduction / gen_elepower_reduction"]


def test_validate_and_runs_warn_on_stderr(tmp_path):
    from test_first_hour import run

    code, out, err = run("params", "validate", "parallel")
    assert code == 0 and "valid parallel parameter set" in out
    assert err.startswith("hdhils: warning: motor_tq_reduction / motor_elepower_reduction")
