"""The battery's step (Ch.1 §6-3) with the accessories' currents (curr_accessory1, 2 over
vol_accessory): Attached Sheet 2 draws 1 A + 2 A above 200 V, Attached Sheet 1 nothing."""
import pytest

from hdhils.params import reference
from hdhils.plant import driveline as D
from numba import njit


@njit
def _idle(b, x, n):
    current = 0.0
    for _ in range(n):
        current = D.storage_step(b, x, 0.0)
    return current


def test_accessories_draw_their_current_with_no_other_load():
    b = D.compile_storage(reference("series"))
    assert b.any_accessory_current
    x = D.initial_state(b, 60.0, 1.0)
    # the load is the accessories' 3 A at the last terminal voltage: the power 3 A x V_before drawn at
    # the terminals, V_after I = 3 V_before (ERRATA.md "Checks that hold": Sheet 4 starts at 3.00 A)
    _idle(b, x, 5)
    v_before = x[D.V_TERMINAL]
    current = _idle(b, x, 1)
    assert current == pytest.approx(3.0 * v_before / x[D.V_TERMINAL], rel=1e-12)
    assert current == pytest.approx(3.0, rel=1e-7)  # the terminal voltage falls with the SOC, 3.5 uV a step
    assert not D.compile_storage(reference("series"), accessories=(False, False)).any_accessory_current


def test_a_set_without_accessory_current_draws_none():
    b = D.compile_storage(reference("parallel"))
    assert not b.any_accessory_current  # Attached Sheet 1: 0 A at every voltage; not read
    x = D.initial_state(b, 60.0, 2.0)
    assert _idle(b, x, 3) == 0.0 and x[D.SOC] == 60.0
