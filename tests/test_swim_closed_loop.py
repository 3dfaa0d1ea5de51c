"""The robot swims: the paper's pool experiments (4.1-4.3) closed-loop with the pool model, on
the native build and the real AVR image, judged from truth.csv (the true closest approach),
not from the firmware's own estimate; and each failsafe of SCENARIO.md's faults."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from hil.scenario import load
from hil.sim.run import run_scenario

SCEN = Path(__file__).resolve().parents[1] / "hil" / "scenarios"
BACKENDS = [pytest.param("native", marks=pytest.mark.native), pytest.param("avr", marks=pytest.mark.avr)]


def _run(tmp_path, name, backend="native", sets=()):
    scn = load(SCEN / name, [f'sim.backend="{backend}"', *sets])
    return run_scenario(scn, tmp_path)


def _truth(tmp_path):
    with open(tmp_path / "truth.csv") as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_waypoints_a_to_f_with_self_rotation_reach_every_target(tmp_path, backend):
    rep = _run(tmp_path, "waypoints_4_2.toml", backend)
    assert rep["result"] == "complete"
    for t in rep["targets"]:
        assert t["reached"] and t["miss_m"] <= t["accept_m"], t
    # The self-rotations at A and D turned the robot all the way round (truth: unwrapped yaw).
    rows = _truth(tmp_path)
    turned, last = 0.0, rows[0]["yaw_rad"]
    for r in rows:
        d = (r["yaw_rad"] - last + math.pi) % (2 * math.pi) - math.pi
        turned += abs(d)
        last = r["yaw_rad"]
    assert turned >= 2 * 2 * math.pi  # two full turns at least, besides the route's own turns


@pytest.mark.parametrize("backend", BACKENDS)
def test_twelve_target_tour_against_the_plan(tmp_path, backend):
    """The paper's 4.3 tour of 10 targets, start and return, planned by `sur plan` (952.97 cm,
    63.5 s at 0.15 m/s). Intermediate targets: 25 cm acceptance; the return: 10 cm."""
    rep = _run(tmp_path, "tour12_4_3.toml", backend)
    assert rep["result"] == "complete"
    inner, final = rep["targets"][:-1], rep["targets"][-1]
    # Measured (native / avr): worst intermediate miss 0.146 / 0.138 m; return 0.072 / 0.060 m,
    # where the estimate ends 0.005 / 0.026 m from the truth (GUIDE_ACC_MIN 0.3 in the scenario).
    for t in inner:
        assert t["reached"] and t["miss_m"] <= t["accept_m"], t
    assert final["reached"] and final["miss_m"] <= 0.10, final  # 10 cm at the end, in truth
    # the dead reckoning after 9.5 m (0.083 / 0.107 m before vz entered the drag, nav.c)
    assert math.hypot(*rep["end_position_error_m"][:2]) <= 0.05, rep["end_position_error_m"]
    assert rep["path_length_m"] <= 1.10 * 9.5297
    assert rep["mission_time_s"] <= 1.25 * 9.5297 / 0.15
    # the robot's own estimate at the end, against the truth
    assert math.hypot(*rep["end_position_error_m"][:2]) <= 0.20
    if backend == "avr":
        assert rep["firmware"]["step_cycles_max"] <= 80_000  # 25 % of the 20 ms period


def _yaw_wander(tmp_path, t0, t1):
    """RMS of the true heading about its mean over [t0, t1]: how much it wanders (the run's
    line-of-sight heading is steady on a straight run; the mean is the crab angle the side
    force and the guidance settle to)."""
    ys = [r["yaw_rad"] for r in _truth(tmp_path) if t0 <= r["t_s"] <= t1]
    m = sum(ys) / len(ys)
    return math.sqrt(sum((y - m) ** 2 for y in ys) / len(ys))


@pytest.mark.native
def test_yaw_pid_holds_the_heading_against_the_wind(tmp_path):
    """4.1: the 2.7 m straight run under a steady side force, with and without the yaw PID."""
    rep_on = _run(tmp_path / "on", "stability_4_1.toml")
    rep_off = _run(tmp_path / "off", "stability_4_1_no_yaw_pid.toml")
    t0, t1 = rep_on["mission_start_t_s"], rep_off["mission_start_t_s"]
    on = _yaw_wander(tmp_path / "on", t0 + 4.0, t0 + 18.0)   # after the first 4 s: the turn-in
    off = _yaw_wander(tmp_path / "off", t1 + 4.0, t1 + 18.0)
    assert on <= 0.03 and off >= 5 * on, (on, off)         # measured 0.0098 / 0.26 rad


def _texts(rep):
    return [text for _, text in rep["statustext"]]


def _text_time(rep, needle):
    return next(t for t, text in rep["statustext"] if needle in text)


NEUTRAL_US = 1020.0  # 1000 us, within the sequenced pulses' jitter (an ISR in the way: < 20 us)


@pytest.mark.native
def test_imu_silent_stops_the_thrusters_and_the_robot_surfaces(tmp_path):
    rep = _run(tmp_path, "tour6_4_3.toml", sets=["faults.imu_silent_at_s=20.0"])
    assert rep["result"] == "fault"
    t_fault = _text_time(rep, "FAULT: IMU silent")
    assert 20.0 + 0.5 <= t_fault <= 20.0 + 0.5 + 0.05  # FS_IMU_MS 500, seen within a step or two
    rows = _truth(tmp_path)
    after = [r for r in rows if r["t_s"] >= rep["fault_t_s"] + 20.0]
    assert after and max(r["z_m"] for r in after) <= 0.08  # floats at 0.05 m
    assert all(r["motor0_us"] <= NEUTRAL_US and r["motor3_us"] <= NEUTRAL_US for r in rows
               if r["t_s"] >= t_fault + 0.1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_depth_sensor_failing_is_a_fault(tmp_path, backend):
    rep = _run(tmp_path, "tour6_4_3.toml", backend, ["faults.depth_fail_at_s=20.0", "sim.duration_s=40.0"])
    assert rep["result"] == "fault"
    assert 20.0 < _text_time(rep, "FAULT: depth sensor failed") <= 20.3  # three failed transactions


@pytest.mark.native
def test_host_link_lost_the_mission_goes_on(tmp_path):
    rep = _run(tmp_path, "tour6_4_3.toml", sets=["faults.host_link_lost_at_s=15.0"])
    assert rep["result"] == "complete" or rep["mission_complete_t_s"] is None  # nobody hears the end
    rows = _truth(tmp_path)
    end = rows[-1]
    assert math.hypot(end["x_m"], end["y_m"]) <= 0.3  # it swam the whole tour back to the start


@pytest.mark.avr
def test_a_hung_main_loop_is_reset_by_the_watchdog_with_thrusters_neutral(tmp_path):
    rep = _run(tmp_path, "tour6_4_3.toml", "avr", ["faults.hang_at_s=20.0", "sim.duration_s=30.0"])
    assert rep["faults_injected"] == {"hang_at_s": 20.0} and rep["faults_not_applied"] == []
    causes = rep["firmware"].get("reset_causes", [])
    assert 8 in causes, rep["firmware"]
    rows = _truth(tmp_path)
    later = [r for r in rows if 20.3 <= r["t_s"] <= 30.0]
    assert later and all(r["motor0_us"] <= NEUTRAL_US and r["motor2_us"] <= NEUTRAL_US for r in later)


@pytest.mark.native
def test_start_is_refused_without_imu_data_and_says_why(tmp_path):
    rep = _run(tmp_path, "tour6_4_3.toml", sets=["faults.imu_silent_at_s=0.0", "sim.duration_s=8.0"])
    assert rep["host"]["start"] == "MAV_RESULT_DENIED"
    assert any("start refused: no data from the IMU" in t for t in _texts(rep))
    assert rep["mission_time_s"] is None
