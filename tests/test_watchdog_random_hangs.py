"""Hangs at random instructions of the main loop's callees (app_poll, app_tick and what they
call, three levels down, from the ELF's disassembly) on the AVR image, while a ground station
keeps it busy: every hang that is reached is reset by the watchdog within 250 ms of simulated
time, and the robot boots again and reports reset_cause 8 (watchdog) in SUR_STATUS. (No
servo/motor outputs on this branch yet: when AvrSim.actuators() exists, check them neutral.)
The long version (1500 sites) is bench/watchdog.py.

FIRMWARE DEFECT (fixed: system reset mode at 64 ms): the watchdog ran in interrupt-and-reset mode, where (ATmega2560
datasheet, "Watchdog Timer": "Executing the corresponding interrupt vector will clear WDIE and
WDIF automatically by hardware (the Watchdog goes to System Reset Mode)") the reset comes only
after the WDT interrupt has run. A hang with interrupts off (inside a cli ... sei section,
e.g. a function prologue that moves SP, or an ATOMIC_BLOCK) never runs it, so the watchdog
never resets: simavr models exactly that."""

from __future__ import annotations

import random

import pytest

from hil import watchdog
from pathlib import Path

AVR_ELF = Path(__file__).resolve().parent.parent / "build" / "avr" / "sur.elf"

pytestmark = pytest.mark.avr
WATCHDOG = 8
N_SITES = 150


def test_sites_cover_the_loop_and_its_callees():
    sites = watchdog.loop_sites(AVR_ELF)
    funcs = {s.function for s in sites}
    assert {"app_poll", "app_tick", "link_recv", "mission_poll", "params_poll", "hal_uart_read",
            "hal_eeprom_read", "mission_handle"} <= funcs
    assert all(s.address % 2 == 0 for s in sites) and len(sites) > 3000


def test_a_hang_anywhere_in_the_loop_is_reset_within_250_ms(avr_robot):
    sim = avr_robot
    sim.run_seconds(1.1)
    sites = random.Random(70).sample(watchdog.loop_sites(AVR_ELF), N_SITES)
    results = [watchdog.hang_trial(sim, s) for s in sites]
    hit = [r for r in results if r.reached]
    # an idle robot with a ground station runs a part of the loop's callees (the avoidance runs
    # only while swimming among obstacles, the signing only with a key): about a third
    assert len(hit) >= N_SITES // 4, f"only {len(hit)} of {N_SITES} sites reached"
    assert len({r.site.function for r in hit}) >= 10
    # One 64 ms watchdog time-out (system reset mode) after the last feed; the feed is at most
    # one loop pass before the hang: 64 ms less that pass, or a little more, inside 250 ms.
    reset = [r for r in hit if r.hang_to_reset_s is not None]
    worst = max(reset, key=lambda r: r.hang_to_reset_s)
    assert worst.hang_to_reset_s <= 0.250, worst
    assert min(r.hang_to_reset_s for r in reset) >= 0.040
    assert [r.reset_cause for r in reset] == [WATCHDOG] * len(reset)
    # Last (the firmware defect, fixed): every hang reached was reset.
    never = [(hex(r.site.address), r.site.function, "after cli" if r.site.irq_off else "interrupts on")
             for r in hit if r.hang_to_reset_s is None]
    assert never == [], f"{len(never)} of {len(hit)} hangs never reset: {never[:8]}"


def test_a_hang_with_interrupts_off_is_reset_too(avr_robot):
    """FIRMWARE DEFECT (fixed): a hang between `cli` and the SREG restore (a prologue that
    moves SP, any ATOMIC_BLOCK) must be reset as well. With -mcall-prologues the SP moves are
    in libgcc's __prologue_saves__; the site is the ATOMIC_BLOCK of the port's clock read
    (now_ticks), which every loop pass runs."""
    sim = avr_robot
    sim.run_seconds(1.1)
    site = next(s for s in watchdog.loop_sites(AVR_ELF) if s.function == "now_ticks" and s.irq_off)
    r = watchdog.hang_trial(sim, site)
    assert r.reached
    assert r.hang_to_reset_s is not None and r.hang_to_reset_s <= 0.250, r
    assert r.reset_cause == WATCHDOG
