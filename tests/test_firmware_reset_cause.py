"""The reset cause on a real Mega: its bootloader reads MCUSR and clears it before the
application runs, so the firmware keeps a marker in .noinit RAM too. And the watchdog: a
hung main loop resets the AVR image within 250 ms (one 64 ms time-out in system reset mode,
interrupts on or off). SUR_STATUS.reset_cause carries the MCUSR bits: 1 power-on, 2 external, 8 watchdog."""

from __future__ import annotations

import pytest

from hil.simgcs import SimGcs, mavlink

pytestmark = pytest.mark.avr

POWER_ON, EXTERNAL, WATCHDOG = 1, 2, 8


def _cause(gcs):
    gcs.drain()
    st = gcs.recv("SUR_STATUS", timeout_s=1.5)
    assert st is not None
    return st.reset_cause


def _reboot(gcs, robot, bootloader: bool):
    gcs.drain()
    gcs.send(mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0,
                                                  1, 0, 0, 0, 0, 0, 0))
    assert gcs.recv("COMMAND_ACK", timeout_s=0.5).result == mavlink.MAV_RESULT_ACCEPTED
    n = robot.resets
    robot.run_until(lambda: robot.resets > n, timeout_s=1.0)


@pytest.mark.parametrize("bootloader", [False, True], ids=["no-bootloader", "bootloader-clears-mcusr"])
def test_power_on_external_and_watchdog_resets_are_told_apart(avr_robot, bootloader):
    robot = avr_robot
    gcs = SimGcs(robot)
    robot.bootloader_clears_mcusr(bootloader)
    assert _cause(gcs) == POWER_ON
    _reboot(gcs, robot, bootloader)
    assert _cause(gcs) == WATCHDOG
    robot.reset()  # the reset pin (the button, or DTR through the auto-reset capacitor)
    # simavr sets no EXTRF, so MCUSR is 0 here either way: the marker says "it was running",
    # which without the early-warning interrupt means the pin or the watchdog after a hang.
    assert _cause(gcs) == EXTERNAL | WATCHDOG
    if bootloader:  # the cause came from the .noinit marker (simavr sets no EXTRF anyway)
        assert robot.read_symbol("mcusr_at_boot", 1)[0] == 0


@pytest.mark.parametrize("bootloader", [False, True], ids=["no-bootloader", "bootloader-clears-mcusr"])
@pytest.mark.parametrize("function", ["app_poll", "app_tick"])
def test_a_hung_loop_is_reset_by_the_watchdog_within_250_ms(avr_robot, function, bootloader):
    robot = avr_robot
    gcs = SimGcs(robot)
    robot.bootloader_clears_mcusr(bootloader)
    gcs.run(1.1)
    robot.inject_hang(function)  # undone by the reset: a transient hang
    n = robot.resets
    elapsed = robot.run_until(lambda: robot.resets > n, timeout_s=1.0)
    assert robot.resets == n + 1
    # One 64 ms time-out (8K cycles of 128 kHz, system reset mode) after the last feed, which
    # came at most one 20 ms loop pass after the patch: far inside the 250 ms asked for.
    assert 0.064 <= elapsed <= 0.064 + 0.021, elapsed
    # Without a bootloader MCUSR says watchdog; behind one that cleared it, the marker says
    # "it was running": the pin or the watchdog (0x0A), all a firmware can know then.
    assert _cause(gcs) == (EXTERNAL | WATCHDOG if bootloader else WATCHDOG)
