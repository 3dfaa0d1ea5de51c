"""The simavr runner (hil.backends.avr) on probe firmwares built here with avr-gcc.

The probes (tests/fixtures/avr_probe*.c) are linked the way SIMAVR.md says:
the simavr .mmcu section at 0x910000, so the runner gets MCU and clock from the
image and .data lands where the startup code copies it from.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hil.backends.avr import AvrError, AvrHalted, AvrSim

pytestmark = pytest.mark.avr

REPO = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"
PROBE_DIR = REPO / "build" / "avrprobe"

F_CPU = 16_000_000
# 115200 with U2X: UBRR = 16, 16 MHz / (8 * 17) = 117647 Bd; simavr counts 11 bits a byte
BAUD_ACTUAL = F_CPU / (8 * 17)
BYTE_S = 11 / BAUD_ACTUAL

AVR_CFLAGS = ["-mmcu=atmega2560", "-DF_CPU=16000000UL", "-std=gnu99", "-Os", "-g",
              "-Wall", "-Wextra", "-Werror",
              "-idirafter", "/usr/include/simavr",   # avr/avr_mcu_section.h only
              "-Wl,--section-start=.mmcu=0x910000"]


def build_probe(name: str) -> Path:
    """tests/fixtures/<name>.c -> build/avrprobe/<name>.elf (rebuilt when older)."""
    src = FIXTURES / f"{name}.c"
    elf = PROBE_DIR / f"{name}.elf"
    if elf.exists() and elf.stat().st_mtime >= src.stat().st_mtime:
        return elf
    if shutil.which("avr-gcc") is None:
        pytest.fail("avr-gcc not installed: run `make setup`")
    PROBE_DIR.mkdir(parents=True, exist_ok=True)
    tmp = elf.with_suffix(f".{os.getpid()}.tmp")
    subprocess.run(["avr-gcc", *AVR_CFLAGS, str(src), "-o", str(tmp)], check=True)
    os.replace(tmp, elf)
    return elf


@pytest.fixture(scope="session")
def probe_elf() -> Path:
    return build_probe("avr_probe")


@pytest.fixture
def sim(probe_elf):
    with AvrSim(probe_elf) as s:
        yield s


def _stream(n: int) -> bytes:
    return bytes((i * 7 + 3) & 0xFF for i in range(n))


# ------------------------------------------------------------------ image and clock
def test_mcu_and_clock_come_from_the_mmcu_section(sim):
    assert sim.mmcu == "atmega2560"
    assert sim.frequency == 16_000_000
    assert sim.ramend == 0x21FF
    assert sim.eeprom_size == 4096


def test_initialised_globals_read_their_values(sim):
    # Without the .mmcu section far above flash, simavr loads .data at the wrong
    # flash address and these read 0xFF.
    sim.run_seconds(0.001)
    assert int.from_bytes(sim.read_symbol("probe_magic"), "little") == 0xC0FFEE42
    assert sim.read_symbol("probe_text") == b"SUR-PROBE\0"
    assert sim.symbol("__stack").address == 0x21FF


def test_timer1_ctc_100hz_ticks_exactly_160000_cycles_apart(sim):
    sim.run_seconds(0.5)
    marks = sim.markers()
    # first compare match 10 ms after timer start, then every 10 ms: 49 in 0.5 s
    assert len(marks) == 49
    gaps = {b[0] - a[0] for a, b in zip(marks, marks[1:])}
    assert gaps == {160_000}
    assert [v for _, v in marks] == [i & 0x7F for i in range(1, 50)]
    assert sim.markers() == []          # markers() clears the log


def test_run_cycles_ends_at_the_deadline_of_a_sleeping_core(sim):
    sim.run_seconds(0.001)              # boot, now idle-sleeping between ticks
    for n in (1, 1234, 160_000, 1_000_003):
        start = sim.cycle
        ran = sim.run_cycles(n)
        # simavr counts the sleep instruction's cycle after a timer wake: +1 at most
        # sleeping, +4 (longest instruction) running
        assert n <= ran <= n + 4
        assert sim.cycle - start == ran
    assert sim.time_s == pytest.approx(sim.cycle / 16e6)


# ------------------------------------------------------------------ UARTs
@pytest.mark.parametrize("uart", [0, 1, 2, 3])
def test_uart_echo_of_1000_bytes_through_feed_and_take(sim, uart):
    data = _stream(1000)
    sim.run_seconds(0.001)              # boot: receivers enabled
    sim.feed(uart, data)                # > 63 bytes: the shim tops up simavr's FIFO
    sim.run_seconds(0.050)
    first = sim.take(uart)
    # exactly the line rate: 50 ms / (11 bit / 117647 Bd) = 534.7 byte times,
    # less the first byte's reception before its echo starts
    line_rate_bytes = 0.050 / BYTE_S
    assert line_rate_bytes - 3 <= len(first) <= line_rate_bytes
    assert sim.rx_pending(uart) > 0
    sim.run_seconds(0.150)
    rest = sim.take(uart)
    assert first + rest == data
    assert sim.rx_pending(uart) == 0
    assert sim.tx_dropped(uart) == 0


def test_feed_and_take_from_another_thread_during_a_background_run(sim):
    data = _stream(5000)
    got = b""
    sim.start(pace=None)
    for k in range(0, len(data), 100):
        sim.feed(3, data[k:k + 100])
        got += sim.take(3)
    deadline = time.monotonic() + 5.0
    while len(got) < len(data) and time.monotonic() < deadline:
        time.sleep(0.005)
        got += sim.take(3)
    sim.stop()
    assert got == data


def test_uart_bytes_fed_before_rxen_wait_for_the_receiver(probe_elf):
    with AvrSim(probe_elf) as s:
        s.feed(2, b"early")             # before the firmware has run at all
        s.run_seconds(0.005)
        assert s.take(2) == b"early"


def test_pty_echo_with_pyserial_while_running_paced_in_background(sim):
    import serial
    port = sim.open_pty(0)
    assert port.startswith("/dev/pts/")
    data = _stream(1000)
    with serial.Serial(port, 115200, timeout=0.2) as ser:
        sim.start(pace=1.0)
        t0, c0 = time.monotonic(), sim.cycle
        ser.write(data)
        got = b""
        while len(got) < len(data) and time.monotonic() - t0 < 5.0:
            got += ser.read(len(data) - len(got))
        wall = time.monotonic() - t0
        sim_s = (sim.cycle - c0) / sim.frequency
        sim.stop()
    assert got == data
    # paced: 1000 bytes at the line rate take ~94 ms of simulated = wall time
    assert wall >= 1000 * BYTE_S * 0.9
    assert sim_s == pytest.approx(wall, rel=0.25, abs=0.02)
    assert sim.take(0) == b""           # a bridged UART's output goes to the pty


def test_pymavlink_heartbeat_round_trip_through_the_pty(sim):
    import serial
    import pymavlink.dialects.v20.common as common
    port = sim.open_pty(0)
    with serial.Serial(port, 115200, timeout=0.05) as ser:
        mav = common.MAVLink(ser, srcSystem=255, srcComponent=190)
        sim.start(pace=1.0)
        mav.heartbeat_send(common.MAV_TYPE_GCS, common.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        got = []
        deadline = time.monotonic() + 3.0
        while not got and time.monotonic() < deadline:
            got = mav.parse_buffer(ser.read(64)) or []
        sim.stop()
    # the probe echoes: our own heartbeat comes back, byte for byte, CRC intact
    assert [m.get_type() for m in got] == ["HEARTBEAT"]
    assert got[0].get_srcSystem() == 255 and got[0].type == common.MAV_TYPE_GCS


def test_pty_survives_the_client_closing_and_reopening(sim):
    import serial
    port = sim.open_pty(0)
    sim.start(pace=1.0)
    for text in (b"first client\n", b"second client\n"):
        with serial.Serial(port, 115200, timeout=1.0) as ser:
            ser.write(text)
            assert ser.read(len(text)) == text
    sim.stop()


def test_stack_high_water_from_a_painted_stack(sim):
    sim.paint_stack()
    assert sim.stack_high_water() == 0
    sim.feed(0, _stream(200))
    sim.run_seconds(0.05)
    used = sim.stack_high_water()
    # main's frame plus a USART RX ISR (return address, SREG, call-clobbered regs)
    assert 10 <= used <= 64


def test_run_until_returns_simulated_time_or_times_out(sim):
    sim.feed(1, b"ping")
    got = bytearray()
    took = sim.run_until(lambda: got.extend(sim.take(1)) or got == b"ping", timeout_s=0.1)
    assert 4 * BYTE_S <= took <= 0.01
    with pytest.raises(TimeoutError):
        sim.run_until(lambda: False, timeout_s=0.02)


def test_background_run_keeps_wall_clock_pace(sim):
    sim.start(pace=1.0)
    time.sleep(0.05)
    c0, t0 = sim.cycle, time.monotonic()
    time.sleep(0.4)
    rate = (sim.cycle - c0) / (time.monotonic() - t0)
    sim.stop()
    assert rate == pytest.approx(16e6, rel=0.1)


# ------------------------------------------------------------------ EEPROM and reset
def test_eeprom_set_get_and_survival_across_reset(sim):
    pattern = bytes(range(256)) * 2
    sim.eeprom_write(pattern, offset=1000)
    sim.eeprom_write(b"\x29")           # boot counter at byte 0: 41
    assert sim.eeprom_read()[1000:1512] == pattern
    assert len(sim.eeprom_read()) == 4096

    sim.run_seconds(0.010)              # the probe increments the counter at boot
    assert sim.read_symbol("boot_count") == b"\x2a"
    assert sim.eeprom_read(0, 1) == b"\x2a"

    sim.reset()
    sim.run_seconds(0.010)
    assert sim.resets == 1
    assert sim.read_symbol("boot_count") == b"\x2b"
    image = sim.eeprom_read()
    assert image[0] == 0x2B and image[1000:1512] == pattern

    # timers re-armed after the reset: ticks still exactly 10 ms apart
    sim.markers()
    sim.run_seconds(0.1)
    marks = sim.markers()
    assert {b[0] - a[0] for a, b in zip(marks, marks[1:])} == {160_000}


def test_reset_during_a_background_run(sim):
    sim.start(pace=None)
    time.sleep(0.05)
    sim.reset()
    time.sleep(0.05)
    sim.stop()
    assert sim.resets == 1
    assert sim.read_symbol("boot_count") == b"\x01"   # 0xFF + 1, then 0x00 + 1


def test_eeprom_out_of_range_is_an_error(sim):
    with pytest.raises(AvrError, match="outside"):
        sim.eeprom_write(b"xx", offset=4095)
    with pytest.raises(AvrError, match="outside"):
        sim.read_ram(0x21FF, 2)


def test_watchdog_resets_rearm_the_runner_timers():
    # The probe enables a 15 ms watchdog and never feeds it: simavr resets the
    # core (avr_reset, which cancels all cycle timers) every ~16 ms.
    with AvrSim(build_probe("avr_probe_wdt")) as s:
        s.run_seconds(0.1)
        assert s.resets >= 5
        # the runner still stops exactly and still paces after the resets
        start = s.cycle
        assert s.run_cycles(160_000) <= 160_004 and s.cycle - start >= 160_000
        marks = s.markers()
        assert len(marks) == s.resets + 1             # one boot marker per start
        assert all(v == 0x08 for _, v in marks[1:])   # MCUSR.WDRF after a watchdog reset


# ------------------------------------------------------------------ errors
def test_missing_elf_raises_a_clear_error(tmp_path):
    with pytest.raises(AvrError, match="does not exist"):
        AvrSim(tmp_path / "nope.elf")


def test_non_avr_elf_raises_a_clear_error(tmp_path):
    with pytest.raises(AvrError, match="not AVR|machine"):
        AvrSim(sys.executable)
    junk = tmp_path / "junk.elf"
    junk.write_bytes(b"not an elf at all, just text\n" * 4)
    with pytest.raises(AvrError, match="not an ELF"):
        AvrSim(junk)


def test_truncated_avr_elf_raises_a_clear_error(probe_elf, tmp_path):
    cut = tmp_path / "cut.elf"
    cut.write_bytes(probe_elf.read_bytes()[:3000])
    with pytest.raises(AvrError, match="no program"):
        AvrSim(cut)


def test_image_without_mmcu_section_warns_and_runs_at_16mhz(probe_elf, tmp_path):
    bare = tmp_path / "bare.elf"
    subprocess.run(["avr-objcopy", "-R", ".mmcu", str(probe_elf), str(bare)], check=True)
    with pytest.warns(RuntimeWarning, match=".mmcu"):
        s = AvrSim(bare)
    with s:
        assert s.frequency == 16_000_000        # the fallback clock
        s.run_seconds(0.001)
        assert int.from_bytes(s.read_symbol("probe_magic"), "little") == 0xC0FFEE42


def test_mmcu_section_left_in_flash_is_refused(tmp_path):
    # Linked without --section-start, .mmcu lands between .text and the .data
    # load image, and simavr then loads .data where crt does not copy it from.
    elf = tmp_path / "mmcu_in_flash.elf"
    flags = [f for f in AVR_CFLAGS if not f.startswith("-Wl,--section-start")]
    subprocess.run(["avr-gcc", *flags, str(FIXTURES / "avr_probe.c"), "-o", str(elf)], check=True)
    with pytest.raises(AvrError, match="section-start=.mmcu=0x910000"):
        AvrSim(elf)


def test_a_halted_core_raises_avrhalted():
    with AvrSim(build_probe("avr_probe_halt")) as s:
        with pytest.raises(AvrHalted, match="done"):
            s.run_seconds(0.01)
        assert s.markers()[0][1] == 1


# ------------------------------------------------------------------ CLI
def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "hil", "avr", *args]


def test_cli_runs_for_seconds_and_persists_eeprom(probe_elf, tmp_path):
    ee = tmp_path / "ee.bin"
    for expected in (0x00, 0x01):       # boot counter: 0xFF + 1, then + 1
        res = subprocess.run(_cli("--elf", str(probe_elf), "--pace", "0", "--seconds", "0.05",
                                  "--eeprom", str(ee)),
                             cwd=REPO, capture_output=True, text=True, timeout=30)
        assert res.returncode == 0, res.stderr
        assert res.stdout.startswith("robot on /dev/pts/")
        image = ee.read_bytes()
        assert len(image) == 4096 and image[0] == expected


def test_cli_stops_on_sigterm_and_saves(probe_elf, tmp_path):
    ee, link = tmp_path / "ee.bin", tmp_path / "pty.txt"
    proc = subprocess.Popen(_cli("--elf", str(probe_elf), "--eeprom", str(ee),
                                 "--link-file", str(link)),
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("robot on /dev/pts/")
        assert link.read_text().strip() == line.split()[-1]
        time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert ee.read_bytes()[0] == 0x00
    assert not link.exists()


def test_cli_missing_elf_fails_with_a_message(tmp_path):
    res = subprocess.run(_cli("--elf", str(tmp_path / "none.elf")), cwd=REPO,
                         capture_output=True, text=True, timeout=30)
    assert res.returncode == 1
    assert "does not exist" in res.stderr


# ------------------------------------------------------------------ the robot image
SUR_ELF = REPO / "build" / "avr" / "sur.elf"


def test_robot_image_boots_and_sends_heartbeats_on_usart0():
    import pymavlink.dialects.v20.common as common
    with AvrSim(SUR_ELF) as s:
        s.run_seconds(2.5)
        parser = common.MAVLink(None)
        msgs = parser.parse_buffer(s.take(0)) or []
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert len(beats) >= 2                       # 1 Hz
    assert all(m.type == common.MAV_TYPE_SUBMARINE for m in beats)
