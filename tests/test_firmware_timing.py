"""CPU cost of the real image, in simavr cycles (deterministic, so asserted)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil.backends.avr import marker_spans
from hil.scenario import load
from hil.sim.run import run_scenario
from hil.simgcs import SimGcs

pytestmark = pytest.mark.avr

F_CPU = 16_000_000
STEP_BUDGET = F_CPU // 50  # one 50 Hz period
SCEN = Path(__file__).resolve().parents[1] / "hil" / "scenarios"


def step_cycles(sim, seconds):
    """Cycles between the GPIOR0 markers 1 and 2 around each app_tick."""
    sim.markers()
    sim.run_seconds(seconds)
    return [d for _, d in marker_spans(sim.markers())]


def test_tick_runs_at_50_hz_exactly(avr_robot):
    avr_robot.run_seconds(0.5)
    avr_robot.markers()
    avr_robot.run_seconds(1.0)
    starts = [c for c, v in avr_robot.markers() if v == 1]
    assert len(starts) == 50
    gaps = [b - a for a, b in zip(starts, starts[1:])]
    # Timer1 matches every 320000 cycles exactly; the loop starts the step a few tens of
    # cycles after the match, depending on what it was doing (asleep, in an ISR).
    assert all(abs(g - STEP_BUDGET) <= 64 for g in gaps), (min(gaps), max(gaps))
    assert abs((starts[-1] - starts[0]) - 49 * STEP_BUDGET) <= 64


def test_idle_step_costs_under_ten_percent_of_its_period(avr_robot):
    """Disarmed, the step still runs the whole chain (sensors, navigation, neutral outputs,
    telemetry): measured 21055 cycles median (6.6 % of the period)."""
    avr_robot.run_seconds(1.0)
    steps = step_cycles(avr_robot, 2.0)
    assert len(steps) == 100
    steps.sort()
    assert steps[len(steps) // 2] <= STEP_BUDGET // 10
    assert steps[-1] <= STEP_BUDGET // 4            # 80 000 cycles: the worst-step budget


def test_a_100_item_upload_keeps_the_loop_far_from_its_budget(avr_robot):
    gcs = SimGcs(avr_robot)
    avr_robot.markers()
    gcs.upload([(1.0, 1.0, 0.3)] * 100)
    spans = marker_spans(avr_robot.markers())
    starts = [t for t, _ in spans]
    assert max(d for _, d in spans) <= STEP_BUDGET // 4  # measured 35554
    gaps = [b - a for a, b in zip(starts, starts[1:])]
    assert max(gaps) <= STEP_BUDGET + 20_000  # a tick waits at most for one poll (measured +5886)


def test_app_poll_is_timed_too_and_stays_short_during_upload_and_download(avr_robot):
    """GPIOR0 3/4 bracket each app_poll. hal_eeprom_read waits for the byte being programmed
    (at most one 3.4 ms byte time, 54400 cycles): a download served while a commit is still
    programming can meet that wait; everything else is short."""
    gcs = SimGcs(avr_robot)
    avr_robot.markers()
    gcs.upload([(1.0, 1.0, 0.3)] * 40)
    gcs.download()
    marks = avr_robot.markers()
    polls = [d for _, d in marker_spans(marks, start=3, end=4)]
    assert len(polls) > 100
    polls.sort()
    assert polls[len(polls) // 2] <= 4_000  # measured 3275 (a clock read a link_recv call)
    assert polls[-1] <= 54_400 + 20_000  # one EEPROM byte time plus a frame's handling


def test_worst_step_with_four_obstacles_reported_stays_within_a_quarter_period(tmp_path):
    """The issue's budget with camera traffic: avoid_cost_four.toml (the camera model reports
    four spheres at 20 Hz over USART1 at 250 000 baud, one of them on the track; the avoidance
    updates run between the steps), the whole 40 s scenario (~12 s of wall time). Every 50 Hz
    step, the interrupts that fall into it included (GPIOR0 1 -> 2 around app_tick, report
    key firmware.step_cycles_marked_max), within 80 000 cycles. Measured: worst 63 708,
    99th percentile 60 113 (before the step's cost was cut: 90 947 / 76 814)."""
    scn = load(SCEN / "avoid_cost_four.toml", ['sim.backend="avr"'])
    rep = run_scenario(scn, tmp_path, plots=False)
    fw = rep["firmware"]
    assert rep["mission_start_t_s"] is not None
    assert rep["tlog_packets"]["camera"] > 500 and rep["bytes_dropped"]["camera"] == 0  # the reports came
    assert fw["avoid_updates"] > 300                       # 12.5 Hz while it swam to the target
    assert fw["step_cycles_marked_p99"] is not None
    assert fw["step_cycles_marked_max"] <= STEP_BUDGET // 4  # 80 000 cycles: 25 % of the period
    assert fw["step_cycles_max"] <= STEP_BUDGET // 4         # the firmware's own figure (SUR_STATUS) too
