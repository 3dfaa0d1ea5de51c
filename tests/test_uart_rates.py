"""Line rates the 16 MHz clock can make, and a line model that shows a wrong choice.

The camera and the IMU send at exact rates, so their USARTs run at rates 16 MHz makes within
1 %: 250000 (exact) and 38400 (+0.16 %). The host link stays at 115200 (117647, +2.1 %): the
Mega's USB bridge is clocked from the same crystal. hil.link.uart_line samples each bit as
the ATmega2560's receiver does; the tests say where it starts to fail."""

from __future__ import annotations

import random

import pytest

from hil.link.uart_line import UartLine, avr_rate
from hil.simgcs import SimGcs, mavlink

_rng = random.Random(40)
DATA = bytes(_rng.randrange(256) for _ in range(20000))


def _bad_fraction(tx, rx, u2x=True):
    line = UartLine(tx, rx, u2x, seed=41)
    bad = 0
    for b in DATA:
        v, fe = line.byte(b)
        bad += v != b or fe
    return bad / len(DATA)


def test_avr_rates_from_16_mhz():
    assert avr_rate(115200) == pytest.approx(117647.06, abs=0.01)  # UBRR 16, +2.12 %
    assert avr_rate(250000) == 250000.0                             # UBRR 7, exact
    assert avr_rate(38400) == pytest.approx(38461.54, abs=0.01)    # UBRR 51, +0.16 %
    assert avr_rate(57600) == pytest.approx(57142.86, abs=0.01)    # UBRR 34, -0.79 %
    assert avr_rate(9600) == pytest.approx(9615.38, abs=0.01)


@pytest.mark.parametrize("tx, rx", [(250000, avr_rate(250000)), (38400, avr_rate(38400)),
                                    (avr_rate(115200), avr_rate(115200)), (57600, avr_rate(57600))])
def test_the_chosen_pairs_carry_every_byte(tx, rx):
    assert _bad_fraction(tx, rx) == 0.0


@pytest.mark.parametrize("mismatch, at_least", [(0.05, 0.002), (0.06, 0.1), (-0.04, 0.1), (-0.07, 0.9)])
def test_a_rate_far_enough_off_gives_framing_errors(mismatch, at_least):
    assert _bad_fraction(38400, 38400 * (1 + mismatch)) >= at_least


def test_a_sender_at_the_factory_9600_is_garbage_at_38400():
    assert _bad_fraction(9600, avr_rate(38400)) > 0.99


def test_the_sampling_margin_runs_from_about_minus_4_to_plus_5_percent():
    """What the model says about 2.1 %: inside the receiver's sampling margin (a slow
    receiver fails from about -4 %, a fast one from about +5 %, with 5 % edge uncertainty),
    but outside the datasheet's recommended receiver error for U2X, 8 data bits (+-1.5 %),
    which leaves room for the other end's error and for noise. The links whose senders are
    exact therefore use rates 16 MHz makes within 1 %."""
    assert _bad_fraction(115200, avr_rate(115200)) == 0.0  # +2.1 %
    assert _bad_fraction(avr_rate(115200), 115200) == 0.0  # -2.1 %: the Mega into an exact receiver
    assert _bad_fraction(115200, 115200 * 1.045) == 0.0
    assert _bad_fraction(115200, 115200 * 0.97) == 0.0
    assert _bad_fraction(115200, 115200 * 0.96) > 0.1


def test_the_firmware_runs_its_links_at_the_chosen_rates(robot):
    robot.run_seconds(0.05)
    assert robot.uart_baud(0) == pytest.approx(117647.06, abs=1)
    assert robot.uart_baud(1) == 250000.0
    assert robot.uart_baud(2) == pytest.approx(38461.54, abs=1)


def _obstacle_frames(n):
    cam = mavlink.MAVLink(None, srcSystem=1, srcComponent=mavlink.MAV_COMP_ID_CAMERA)
    return b"".join(mavlink.MAVLink_sur_obstacle_message(i, 1.0, 0.0, 0.0, 0, 0, 0, 0.2, 0.2, 0.05, 0.01, 0.02,
                                                         3, 1).pack(cam) for i in range(n))


@pytest.mark.native
@pytest.mark.parametrize("peer_baud, clean", [(250000, True), (250000 * 1.06, False), (250000 * 0.95, False)])
def test_camera_frames_at_the_right_rate_arrive_and_off_rate_ones_fail(native_robot, peer_baud, clean):
    """Framing errors reach the firmware's rx_errors on the native port (simavr 1.6 cannot
    raise FE: there a wrong rate shows as frames lost)."""
    robot = native_robot
    gcs = SimGcs(robot)
    robot.set_peer_baud(1, peer_baud, seed=42)
    robot.feed(1, _obstacle_frames(40))
    gcs.run(1.2)
    st = [m for m in gcs.inbox if m.get_type() == "SUR_STATUS"][-1]
    assert (st.rx_errors == 0) == clean, st.rx_errors
