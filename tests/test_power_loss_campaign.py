"""Resets at random instants of uploads and of clears on the AVR image (a short run; the
>= 200-per-operation campaign is bench/power_loss.py in `make bench`): never a mixed mission,
and the sample straddles the commit (both outcomes seen)."""

from __future__ import annotations

import pytest

from hil import power


@pytest.mark.avr
@pytest.mark.parametrize("op", ["upload", "clear"])
def test_resets_during_an_operation_never_leave_a_mixed_mission(avr_robot, op):
    out = power.campaign(avr_robot, op, 50, seed=80)
    assert out["mixed"] == 0, out
    assert out["old"] > 0 and out["new"] > 0, out
    assert sum(out.values()) == 50
