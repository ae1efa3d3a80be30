"""Standard vehicle specifications by fuel-economy category (Kokujikan No. 281, Ch.3 Attached
Sheet 1, Tables 1-4) and the coefficients derived from them (Ch.1 §10-5).

Test mass W (§10-5): trucks  kerb mass + maximum loading capacity / 2 + 55 kg;
route and general buses kerb mass + riding capacity x 55 / 2 kg; tractors kerb mass
(tractor + trailer) + maximum loading capacity / 2 + 55 kg.

    mu_r  = 0.00513 + 17.6 / W                  [kg/kg]
    mu_aA = 0.00299 * B * H - 0.000832          [kg/(km/h)^2]   (B width, H height in m)

both multiplied by 0.680 for route and general buses ("the rolling resistance coefficient and
air resistance coefficient of route buses or general buses shall be the value obtained by
multiplying by 0.680", §10-5; ``bus_factor_on`` can restrict it to one coefficient).

Reading of the printed tables, decided here:

* Heights and widths: Table 1 and Table 4 print metres with a decimal point (``2.541``); Tables 2
  and 3 print ``2,927`` — the same magnitudes with the decimal comma (or a thousands separator
  of millimetres), so they are read as 2.927 m.
* Table 2 (tractors) has no width column: the width is taken as 2.490 m, the standard width of
  the heaviest trucks (T9-T11) and of the largest buses, the legal maximum class; a user can
  give the real width.
* Intercity running ratios: each table prints the ratio on its first row only (T1 10 %, BR1 0 %,
  B1 10 %) and leaves the cells below empty — merged cells in the original — so every row of a
  table takes the printed value; Table 2 prints a ratio on both rows (TT1 20 %, TT2 10 %).
  A user whose authority gives another ratio can pass it (``intercity_ratio_pct``).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from hdhils.errors import HdhilsError

PERSON_MASS_KG = 55.0  # Ch.1 §10-5: per person (driver for trucks, riders for buses, counted / 2)
MU_R_A, MU_R_B = 0.00513, 17.6  # Ch.1 §10-5: mu_r = 0.00513 + 17.6 / W
MU_A_A, MU_A_B = 0.00299, 0.000832  # Ch.1 §10-5: mu_a*A = 0.00299 * B * H - 0.000832
BUS_FACTOR = 0.680  # Ch.1 §10-5: route buses and general buses
TRACTOR_WIDTH_M = 2.490  # not printed in Table 2; see the module docstring

# category: (vehicle type, gross vehicle weight range text, kerb kg, max load kg, riding, height m, width m,
#            intercity %) as printed in Ch.3 Attached Sheet 1 (None: not printed)
_T, _TT, _BR, _B = "truck", "tractor", "route bus", "general bus"
TABLES = {
    "T1": (_T, "3.5 < GVW <= 7.5 t, load <= 1.5 t", 1957, 1490, 3, 1.982, 1.695, 10),
    "T2": (_T, "3.5 < GVW <= 7.5 t, 1.5 < load <= 2 t", 2356, 2000, 3, 2.099, 1.751, 10),
    "T3": (_T, "3.5 < GVW <= 7.5 t, 2 < load <= 3 t", 2652, 2995, 3, 2.041, 1.729, 10),
    "T4": (_T, "3.5 < GVW <= 7.5 t, 3 t < load", 2979, 3749, 3, 2.363, 2.161, 10),
    "T5": (_T, "7.5 < GVW <= 8 t", 3543, 4275, 2, 2.454, 2.235, 10),
    "T6": (_T, "8 < GVW <= 10 t", 3659, 5789, 2, 2.625, 2.239, 10),
    "T7": (_T, "10 < GVW <= 12 t", 4048, 7483, 2, 2.541, 2.350, 10),
    "T8": (_T, "12 < GVW <= 14 t", 4516, 7992, 2, 2.572, 2.379, 10),
    "T9": (_T, "14 < GVW <= 16 t", 5533, 8900, 2, 2.745, 2.480, 10),
    "T10": (_T, "16 < GVW <= 20 t", 8688, 11089, 2, 3.049, 2.490, 10),
    "T11": (_T, "20 t < GVW", 8765, 15530, 2, 2.934, 2.490, 10),
    "TT1": (_TT, "tractor head GVW <= 20 t", 10525, 24000, 2, 2.927, None, 20),
    "TT2": (_TT, "tractor head 20 t < GVW", 19028, 40000, 2, 2.890, None, 10),
    "BR1": (_BR, "6 < GVW <= 8 t", 5186, None, 39, 2.880, 2.072, 0),
    "BR2": (_BR, "8 < GVW <= 10 t", 6672, None, 46, 2.947, 2.301, 0),
    "BR3": (_BR, "10 < GVW <= 12 t", 7324, None, 62, 2.949, 2.304, 0),
    "BR4": (_BR, "12 < GVW <= 14 t", 8654, None, 77, 2.969, 2.385, 0),
    "BR5": (_BR, "14 t < GVW", 9790, None, 79, 2.962, 2.490, 0),
    "B1": (_B, "3.5 < GVW <= 6 t", 3543, None, 29, 2.593, 2.027, 10),
    "B2": (_B, "6 < GVW <= 8 t", 5622, None, 29, 3.019, 2.197, 10),
    "B3": (_B, "8 < GVW <= 10 t", 6608, None, 49, 3.105, 2.314, 10),
    "B4": (_B, "10 < GVW <= 12 t", 8022, None, 58, 3.160, 2.399, 10),
    "B5": (_B, "12 < GVW <= 14 t", 9774, None, 60, 3.168, 2.490, 10),
    "B6": (_B, "14 < GVW <= 16 t", 12110, None, 62, 3.320, 2.490, 10),
    "B7": (_B, "16 t < GVW", 14583, None, 51, 3.668, 2.490, 10),
}


@dataclass(frozen=True)
class CategorySpec:
    category: str
    vehicle_type: str
    gross_vehicle_weight: str
    kerb_mass_kg: float
    max_load_kg: float | None
    riding_capacity: int
    height_m: float
    width_m: float
    test_mass_kg: float
    mu_r: float
    mu_a_A: float
    intercity_ratio_pct: float
    width_assumed: bool = False  # a tractor's width not given: TRACTOR_WIDTH_M (a stand-in)

    def to_json(self) -> dict:
        keys = ("category", "vehicle_type", "kerb_mass_kg", "max_load_kg", "riding_capacity", "height_m", "width_m",
                "width_assumed", "test_mass_kg", "mu_r", "mu_a_A", "intercity_ratio_pct")
        d = asdict(self)
        return {k: d[k] for k in keys}


def test_mass_kg(vehicle_type: str, kerb_mass_kg: float, max_load_kg: float | None, riding_capacity: int) -> float:
    """W of Ch.1 §10-5 for the vehicle type."""
    if vehicle_type in (_BR, _B):
        return kerb_mass_kg + riding_capacity * PERSON_MASS_KG / 2.0
    return kerb_mass_kg + max_load_kg / 2.0 + PERSON_MASS_KG


def rolling_resistance(test_mass: float) -> float:
    """mu_r = 0.00513 + 17.6 / W (Ch.1 §10-5)."""
    return MU_R_A + MU_R_B / test_mass


def air_resistance_area(width_m: float, height_m: float) -> float:
    """mu_a*A = 0.00299 * B * H - 0.000832 (Ch.1 §10-5)."""
    return MU_A_A * width_m * height_m - MU_A_B


def category_spec(category: str, *, width_m: float | None = None, intercity_ratio_pct: float | None = None,
                  bus_factor_on: tuple[str, ...] = ("mu_r", "mu_a_A")) -> CategorySpec:
    """The standard specification of a category, with W, mu_r and mu_a*A."""
    key = category.upper()
    if key not in TABLES:
        raise HdhilsError(f"unknown category {category!r}; expected one of {', '.join(TABLES)}")
    vtype, gvw, kerb, load, riding, height, width, ratio = TABLES[key]
    width = width_m if width_m is not None else (width if width is not None else TRACTOR_WIDTH_M)
    w = test_mass_kg(vtype, kerb, load, riding)
    mu_r, mu_a = rolling_resistance(w), air_resistance_area(width, height)
    if vtype in (_BR, _B):
        mu_r *= BUS_FACTOR if "mu_r" in bus_factor_on else 1.0
        mu_a *= BUS_FACTOR if "mu_a_A" in bus_factor_on else 1.0
    ratio = intercity_ratio_pct if intercity_ratio_pct is not None else ratio
    if not 0.0 <= ratio <= 100.0:
        raise HdhilsError(f"intercity running ratio must be in [0, 100] %, found {ratio:g}")
    return CategorySpec(key, vtype, gvw, float(kerb), None if load is None else float(load), riding, height, width,
                        w, mu_r, mu_a, float(ratio), width_assumed=TABLES[key][6] is None and width_m is None)
