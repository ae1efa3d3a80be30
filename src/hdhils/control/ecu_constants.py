"""The reference ECU models' constants that do not come from the vehicle's set, as options.

The document gives no logic for the reference ECUs (Ch.1 §7); hdhils's are inferred from Attached
Sheets 3 and 4, and some of their constants were fitted to those sheets or chosen so that long
cycles run (docs/reference_ecu.md has each with its source). They apply to every vehicle unless a
constants file says otherwise: a TOML table of ``name = value`` (``--fitted-constants FILE`` of
``simulate``, ``fuel-economy``, ``emission-cycle`` and ``check --mode sils``), e.g.::

    shift_speeds_kmh = [18.0, 28.0, 38.0, 48.0]
    assist_pct = 70.0
    generator_inertia = true      # series: add the set's generator_j to the engine side
    body_inertia_kgm2 = 1325.4    # series: the vehicle body's inertia in place of the set's j1

``generator_inertia`` and ``body_inertia_kgm2`` are the series model's plant options
(:func:`hdhils.plant.series.compile_series`): Attached Sheet 4 is reproduced without the generator's
inertia, so it is left out by default; it accelerates as a body of 1325.4 kgm2 would
(``SHEET_4_BODY_INERTIA_KGM2``), not as the set's j1 = 800, an option since it is read off the sheet.
"""
from __future__ import annotations

import math

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.kernel import record

# the ECU records' fields taken from the vehicle's set (or its engine), or set by an option of their own
FROM_THE_SET = {"shift_open_s", "idle_rpm", "matched_shifts", "engine_at_zero_nm", "engine_at_set_nm",
                "engine_at_full_nm", "fire_rpm", "starter_nm", "upper_rev_rpm"}
PLANT_OPTIONS = {"series": ("generator_inertia", "body_inertia_kgm2"), "parallel": ()}
# Attached Sheet 4 accelerates as Sheet 1's 6000 kg on Sheet 2's tyre would, (ms + 150) rd^2 = 6000 x
# 0.47^2 = 1325.4 kgm2 (issue 26 cause 8), where Sheet 2's j1 = 800 kgm2 with tire_j gives 4144 kg: the
# value docs/series_model_notes.md names for ``body_inertia_kgm2``, a constant read off the sheets
SHEET_4_BODY_INERTIA_KGM2 = 1325.4
PERCENT = {"throttle_pct", "assist_pct", "regen_pct", "soc_min_pct", "soc_max_pct", "charge_below_pct",
           "soc_start_pct", "soc_stop_pct"}


def defaults(ps):
    """The reference ECU record a run of ``ps`` uses without a constants file."""
    if ps.model == "series":
        from hdhils.control.ecu_series import series_ecu_params

        return series_ecu_params(ps)
    from hdhils.control.ecu_parallel import ecu_params

    return ecu_params(ps)


def names(ps) -> list[str]:
    return [k for k in defaults(ps)._fields if k not in FROM_THE_SET] + list(PLANT_OPTIONS[ps.model])


def read_constants(path, ps) -> dict:
    """The constants of a TOML file, each checked against its default's kind and range."""
    import tomllib

    from hdhils.fileio import read_text

    try:
        table = tomllib.loads(read_text(path, "TOML"))
    except tomllib.TOMLDecodeError as e:
        raise HdhilsError(f"{path}: expected TOML, {e}") from None
    return checked(table, ps, str(path))


def checked(table: dict, ps, where: str = "constants") -> dict:
    """``table`` checked: known names, the kind of each default (number, list of numbers, or for
    ``generator_inertia`` true/false), finite values >= 0, percentages <= 100, the SOC windows'
    order, as many shift speeds as gear changes, gears of the set."""
    base = defaults(ps)._asdict()
    allowed = names(ps)
    out = {}
    for name, value in table.items():
        if name not in allowed:
            raise HdhilsError(f"{where}: {name!r} is not a constant of the {ps.model} reference ECU; expected one of "
                              f"{', '.join(allowed)}")
        if name == "generator_inertia":
            if not isinstance(value, bool):
                raise HdhilsError(f"{where}: {name}: expected true or false, found {value!r}")
            out[name] = value
            continue
        if name == "body_inertia_kgm2":
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and value > 0):
                raise HdhilsError(f"{where}: {name}: expected an inertia > 0 kgm2, found {value!r}")
            out[name] = float(value)
            continue
        kind = "a list of numbers" if isinstance(base[name], np.ndarray) else "a number"
        values = value if isinstance(value, list) else [value]
        if (kind == "a number") == isinstance(value, list) or not values or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0 for v in values):
            raise HdhilsError(f"{where}: {name}: expected {kind} >= 0, found {value!r}")
        if name in PERCENT and value > 100.0:
            raise HdhilsError(f"{where}: {name}: expected 0-100 %, found {value!r}")
        out[name] = np.array(values, dtype=float) if kind != "a number" else float(value)
    merged = {**base, **out}
    for low, high in (("soc_min_pct", "soc_max_pct"), ("soc_start_pct", "soc_stop_pct"), ("soc_stop_pct", "soc_max_pct")):
        if low in merged and high in merged and not merged[low] < merged[high] and (low in out or high in out):
            raise HdhilsError(f"{where}: {low} {merged[low]:g} must be below {high} {merged[high]:g}")
    if ps.model == "parallel" and ("gears" in out or "shift_speeds_kmh" in out):
        gears, speeds = merged["gears"], merged["shift_speeds_kmh"]
        if speeds.size != gears.size - 1 or np.any(np.diff(speeds) <= 0):
            raise HdhilsError(f"{where}: shift_speeds_kmh: expected {gears.size - 1} increasing speeds, one per change "
                              f"between the {gears.size} gears, found {speeds.tolist()}")
        missing = [g for g in gears if g not in np.asarray(ps["shift_p"], dtype=float)]
        if missing or np.any(np.diff(gears) <= 0):
            raise HdhilsError(f"{where}: gears: expected increasing positions of the set's shift_p, found "
                              f"{gears.tolist()}")
    return out


def applied(q, constants: dict | None):
    """The ECU record ``q`` with the ``constants`` given (plant options left out), one type per field."""
    given = {k: v for k, v in (constants or {}).items() if k in q._fields}
    return record(type(q), *(given.get(k, v) for k, v in q._asdict().items())) if given else q


def used(ps, constants: dict | None = None) -> dict:
    """The constants a run of ``ps`` used (lists for arrays); for a series set with a generator
    inertia left out, ``generator_j_unused_kgm2``."""
    q = applied(defaults(ps), constants)
    out = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in q._asdict().items() if k not in FROM_THE_SET}
    if ps.model == "series":
        inertia = bool((constants or {}).get("generator_inertia", False))
        out["generator_inertia"] = inertia
        out["body_inertia_kgm2"] = float((constants or {}).get("body_inertia_kgm2", ps["j1"]))
        if not inertia and float(ps["generator_j"]) > 0.0:
            out["generator_j_unused_kgm2"] = float(ps["generator_j"])  # Attached Sheet 4 is reproduced without it
    return out
