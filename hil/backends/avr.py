"""Run the real ATmega2560 image in simavr, cycle-true, and bridge its UARTs.

    with AvrSim("build/avr/sur.elf") as sim:
        port = sim.open_pty(0)          # /dev/pts/N, raw, for pyserial/pymavlink
        sim.feed(2, imu_bytes)          # USART2 <- bytes
        sim.start(pace=1.0)             # background thread, paced to the wall clock
        ...
        out = sim.take(1)               # USART1 -> bytes since the last take

The run loop is C (hil/backends/avr_shim.c, built by hil.backends.avr_build); every method here
is safe to call from another thread while a background run is going.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

from hil.backends import avr_build
from hil.link.uart_line import UartLine

__all__ = ["AvrSim", "AvrError", "AvrHalted", "Symbol", "marker_spans"]

# simavr cpu states (sim_avr.h)
_STATES = {0: "limbo", 1: "stopped", 2: "running", 3: "sleeping", 4: "step",
           5: "step-done", 6: "done", 7: "crashed"}
_LOG_ERROR = 2
_DATA_BASE = 0x800000   # avr-gcc's offset of the data space in ELF addresses
_EEPROM_BASE = 0x810000


class AvrError(RuntimeError):
    """Anything the runner cannot do: bad image, bad argument, core halted."""


class AvrHalted(AvrError):
    """The simulated core stopped (sleep with interrupts off, or a crash)."""


@dataclass(frozen=True)
class Symbol:
    name: str
    address: int        # data-space address for RAM symbols, byte address for flash
    size: int           # 0 when the ELF does not say
    kind: str           # avr-nm type letter (T, D, B, ...)
    space: str          # "data", "flash", "eeprom" or "abs"


class AvrSim:
    """One simulated ATmega2560 running an ELF image.

    elf_path: image built with the simavr .mmcu section (see ../shared/SIMAVR.md);
    mmcu, frequency: used only when the image has no .mmcu section.
    log_level: simavr log level (2 = errors, 3 = warnings, 4 = trace);
    messages at level <= 2 also go to stderr, all are kept for log().
    """

    UARTS = 4

    def __init__(self, elf_path, *, mmcu: str = "atmega2560", frequency: int = 16_000_000,
                 log_level: int = _LOG_ERROR):
        self._s = None
        self._thread: threading.Thread | None = None
        self._thread_stop = threading.Event()
        self._thread_error: BaseException | None = None
        self._symbols: dict[str, Symbol] | None = None
        self._ptys: dict[int, str] = {}
        self._lines: dict[int, UartLine] = {}
        self._mod = avr_build.load()
        self._ffi, self._lib = self._mod.ffi, self._mod.lib
        self.elf_path = Path(elf_path)
        err = self._ffi.new("char[]", 1024)
        if not self.elf_path.is_file():
            raise AvrError(f"AVR image {self.elf_path} does not exist")
        mmcu_addr = _section_addresses(self.elf_path).get(".mmcu")
        if mmcu_addr is not None and mmcu_addr < _DATA_BASE:
            # simavr then loads .data right after .text, ignoring the gap the
            # .mmcu bytes leave in flash: every initialised global reads 0xFF.
            raise AvrError(f"{self.elf_path}: the simavr .mmcu section sits in flash at "
                           f"0x{mmcu_addr:x}, which breaks simavr's .data load; link with "
                           "-Wl,--section-start=.mmcu=0x910000")
        s = self._lib.avrs_new(str(self.elf_path).encode(), mmcu.encode(), frequency,
                               log_level, err, len(err))
        if s == self._ffi.NULL:
            raise AvrError(self._ffi.string(err).decode(errors="replace"))
        self._s = s
        if not self._lib.avrs_has_mmcu_section(s):
            warnings.warn(f"{self.elf_path} has no simavr .mmcu section: running as "
                          f"{mmcu} at {self.frequency} Hz", RuntimeWarning, stacklevel=2)

    # ------------------------------------------------------------ life cycle
    def close(self) -> None:
        """Stops a background run and frees the core (and its ptys)."""
        if self._s is None:
            return
        try:
            self.stop(raise_error=False)
        finally:
            self._lib.avrs_free(self._s)
            self._s = None

    def __enter__(self) -> "AvrSim":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def _core(self):
        if self._s is None:
            raise AvrError("the simulator is closed")
        return self._s

    # ------------------------------------------------------------ clock
    @property
    def frequency(self) -> int:
        """Core clock in Hz (from the image's .mmcu section)."""
        return int(self._lib.avrs_frequency(self._core()))

    @property
    def mmcu(self) -> str:
        return self._ffi.string(self._lib.avrs_mmcu(self._core())).decode()

    @property
    def cycle(self) -> int:
        """Simulated cycles since power-on (resets do not clear it)."""
        return int(self._lib.avrs_cycle(self._core()))

    @property
    def time_s(self) -> float:
        """Simulated time since power-on, cycle / frequency."""
        return self.cycle / self.frequency

    @property
    def pc(self) -> int:
        """Program counter as a byte address."""
        return int(self._lib.avrs_pc(self._core()))

    @property
    def state(self) -> str:
        """simavr cpu state: 'running', 'sleeping', 'done', 'crashed', ..."""
        return _STATES.get(self._lib.avrs_state(self._core()), "unknown")

    @property
    def resets(self) -> int:
        """Resets since load (reset() calls and watchdog resets)."""
        return int(self._lib.avrs_reset_count(self._core()))

    @property
    def running(self) -> bool:
        """True while a background run (start()) is going."""
        return self._thread is not None and self._thread.is_alive()

    # ------------------------------------------------------------ running
    def run_cycles(self, n: int, pace: float | None = None) -> int:
        """Runs n cycles; returns the cycles actually run.

        pace: None or 0 runs as fast as possible; 1.0 keeps simulated time with
        the wall clock (2.0 twice as fast). A sleeping core stops exactly at the
        deadline; a running one may finish its last instruction (<= 4 cycles over).
        Raises AvrHalted if the core stops, AvrError during a background run.
        """
        if self.running:
            raise AvrError("run_cycles() during a background run; stop() first")
        return self._run(int(n), pace)

    def run_seconds(self, seconds: float, pace: float | None = None) -> int:
        """run_cycles() for round(seconds * frequency) cycles."""
        return self.run_cycles(round(seconds * self.frequency), pace)

    def _run(self, n: int, pace: float | None) -> int:
        if n < 0:
            raise AvrError(f"cannot run a negative number of cycles ({n})")
        s = self._core()
        start = self._lib.avrs_cycle(s)
        rc = self._lib.avrs_run(s, n, float(pace or 0.0))
        ran = int(self._lib.avrs_cycle(s) - start)
        if rc == self._lib.AVRS_RUN_HALTED:
            log = self.log().strip()
            raise AvrHalted(f"AVR core {self.state} at pc 0x{self.pc:05x}, cycle {self.cycle}"
                            + (f": {log}" if log else ""))
        return ran

    def run_until(self, condition, timeout_s: float, step_s: float = 0.001,
                  pace: float | None = None) -> float:
        """Runs in steps of step_s simulated seconds until condition() is true;
        returns the simulated seconds it took. Raises TimeoutError after
        timeout_s simulated seconds."""
        start = self.cycle
        step = max(1, round(step_s * self.frequency))
        limit = start + round(timeout_s * self.frequency)
        while not condition():
            if self.cycle >= limit:
                raise TimeoutError(f"condition not met within {timeout_s} s of simulated time")
            self.run_cycles(min(step, limit - self.cycle), pace)
        return (self.cycle - start) / self.frequency

    def start(self, pace: float | None = 1.0, chunk_s: float = 0.01) -> None:
        """Runs in a background thread, chunk_s of simulated time per C call,
        until stop(). pace as in run_cycles (default 1.0: real time)."""
        if self.running:
            raise AvrError("already running in the background")
        chunk = max(1, round(chunk_s * self.frequency))
        self._thread_stop.clear()
        self._thread_error = None

        def loop():
            try:
                while not self._thread_stop.is_set():
                    self._run(chunk, pace)
            except BaseException as exc:  # reported by stop()
                self._thread_error = exc

        self._thread = threading.Thread(target=loop, name=f"avrsim-{self.elf_path.name}",
                                        daemon=True)
        self._thread.start()

    def stop(self, raise_error: bool = True) -> None:
        """Ends a background run and joins its thread. Re-raises an error the
        run ended with (e.g. AvrHalted) unless raise_error is False."""
        t = self._thread
        if t is not None:
            self._thread_stop.set()
            if self._s is not None:
                self._lib.avrs_stop(self._s)
            t.join()
            self._thread = None
        err, self._thread_error = self._thread_error, None
        if err is not None and raise_error:
            raise err

    def interrupt(self) -> None:
        """Makes a run_cycles() going in another thread return early (within a
        housekeeping interval). Safe from a signal handler."""
        if self._s is not None:
            self._lib.avrs_stop(self._s)

    @property
    def background_error(self) -> BaseException | None:
        """The exception a background run ended with, if it ended by itself."""
        return self._thread_error

    def reset(self) -> None:
        """avr_reset(): core and peripherals reset, EEPROM and cycle count kept.
        Works during a background run (takes effect at the next housekeeping
        point, within a few thousand cycles)."""
        self._lib.avrs_reset(self._core())

    # ------------------------------------------------------------ UARTs
    def _uart(self, i: int) -> int:
        if not 0 <= i < self.UARTS:
            raise AvrError(f"no UART {i} (the ATmega2560 has USART0..3)")
        return i

    # USARTn's UCSRnA and UBRRnL/H in data space (ATmega2560 register summary).
    _UART_REGS = {0: (0xC0, 0xC4), 1: (0xC8, 0xCC), 2: (0xD0, 0xD4), 3: (0x130, 0x134)}

    def uart_baud(self, i: int) -> float:
        """The rate USART i runs at now, from its UBRR and U2X bits, baud."""
        ucsra, ubrrl = self._UART_REGS[self._uart(i)]
        a = self.read_ram(ucsra, 1)[0]
        lo, hi = self.read_ram(ubrrl, 2)
        ubrr = lo | ((hi & 0x0F) << 8)
        return self.frequency / ((8 if a & 0x02 else 16) * (ubrr + 1))

    def set_peer_baud(self, i: int, baud: float | None, seed: int = 0) -> None:
        """The real rate of the device sending into USART i (None: the same as the robot's).
        Bytes fed are then received as the USART's sampling of the sender's bits makes them
        (hil.link.uart_line): garbled or lost when the rates disagree too much."""
        if baud is None:
            self._lines.pop(self._uart(i), None)
        else:
            self._lines[self._uart(i)] = UartLine(float(baud), self.uart_baud(i), seed=seed)

    def feed(self, i: int, data: bytes) -> None:
        """Queues bytes for USART i's receiver. They enter simavr's 63-byte FIFO
        as it drains, at the line rate; bytes wait while RXEN is off."""
        data = bytes(data)
        line = self._lines.get(self._uart(i))
        if line is not None:
            line.rx_baud = self.uart_baud(i)
            data = line.carry(data)
        if not data:
            return
        if self._lib.avrs_feed(self._core(), self._uart(i), data, len(data)) < 0:
            raise AvrError(f"UART{i} receive queue full ({self._lib.AVRS_RXQ_MAX} bytes)")

    def rx_pending(self, i: int) -> int:
        """Bytes fed to USART i that have not entered the UART yet."""
        return int(self._lib.avrs_rx_pending(self._core(), self._uart(i)))

    def take(self, i: int) -> bytes:
        """Bytes USART i transmitted since the last take (empty for a pty-bridged UART)."""
        s, u = self._core(), self._uart(i)
        buf = self._ffi.new("uint8_t[]", 65536)
        parts = []
        while True:
            n = self._lib.avrs_take(s, u, buf, len(buf))
            if n <= 0:
                break
            parts.append(bytes(self._ffi.buffer(buf, n)))
            if n < len(buf):
                break
        return b"".join(parts)

    def tx_dropped(self, i: int) -> int:
        """Output bytes of USART i dropped because nobody took them."""
        return int(self._lib.avrs_tx_dropped(self._core(), self._uart(i)))

    def open_pty(self, i: int = 0) -> str:
        """Bridges USART i to a new pty in raw mode; returns the slave path
        (/dev/pts/N). Its output then goes to the pty instead of take().
        Open the port with pyserial before the firmware talks (opening flushes)."""
        if i in self._ptys:
            return self._ptys[i]
        name = self._ffi.new("char[]", 128)
        if self._lib.avrs_open_pty(self._core(), self._uart(i), name, len(name)) < 0:
            raise AvrError(f"cannot open a pty for UART{i}")
        self._ptys[i] = self._ffi.string(name).decode()
        return self._ptys[i]

    # ------------------------------------------------------------ memories
    @property
    def eeprom_size(self) -> int:
        return int(self._lib.avrs_eeprom_size(self._core()))

    def eeprom_read(self, offset: int = 0, n: int | None = None) -> bytes:
        """The EEPROM image (all 4096 bytes by default)."""
        size = self.eeprom_size
        n = size - offset if n is None else n
        if offset < 0 or n <= 0 or offset + n > size:
            raise AvrError(f"EEPROM read {offset}+{n} outside 0..{size}")
        buf = self._ffi.new("uint8_t[]", n)
        if self._lib.avrs_eeprom_read(self._core(), buf, offset, n) < 0:
            raise AvrError("EEPROM read failed")
        return bytes(self._ffi.buffer(buf, n))

    def eeprom_write(self, data: bytes, offset: int = 0) -> None:
        """Writes bytes into the EEPROM image at offset (as a programmer would)."""
        data = bytes(data)
        size = self.eeprom_size
        if offset < 0 or not data or offset + len(data) > size:
            raise AvrError(f"EEPROM write {offset}+{len(data)} outside 0..{size}")
        if self._lib.avrs_eeprom_write(self._core(), data, offset, len(data)) < 0:
            raise AvrError("EEPROM write failed")

    @property
    def ramend(self) -> int:
        """Last data-space address (0x21FF on the ATmega2560)."""
        return int(self._lib.avrs_ramend(self._core()))

    def read_ram(self, addr: int, n: int) -> bytes:
        """n bytes of the data space (registers, I/O, SRAM) from addr."""
        if addr < 0 or n < 0 or addr + n > self.ramend + 1:
            raise AvrError(f"data read 0x{addr:04x}+{n} outside 0..0x{self.ramend:04x}")
        buf = self._ffi.new("uint8_t[]", max(n, 1))
        self._lib.avrs_read_ram(self._core(), addr, buf, n)
        return bytes(self._ffi.buffer(buf, n))

    def write_ram(self, addr: int, data: bytes) -> None:
        """Writes the data space directly (a harness aid: no I/O callbacks fire)."""
        data = bytes(data)
        if addr < 0 or addr + len(data) > self.ramend + 1:
            raise AvrError(f"data write 0x{addr:04x}+{len(data)} outside 0..0x{self.ramend:04x}")
        if data:
            self._lib.avrs_write_ram(self._core(), addr, data, len(data))

    def inject_hang(self, function: str = "app_poll", until_reset: bool = True) -> None:
        """Harness: the next call of function never returns (its first instruction becomes
        `rjmp .-2`, an endless loop with interrupts as they were): a hung main loop. With
        until_reset the patch is undone by the next reset (a transient fault the watchdog
        ends); without, it stays (a bug: the firmware hangs again after each reset)."""
        sym = self.symbol(function)
        if sym.space != "flash":
            raise AvrError(f"{function} is not code ({sym.space})")
        if until_reset:
            rc = self._lib.avrs_patch_until_reset(self._core(), sym.address, b"\xff\xcf")
        else:
            rc = self._lib.avrs_write_flash(self._core(), sym.address, b"\xff\xcf", 2)
        if rc < 0:
            raise AvrError(f"cannot patch {function} at 0x{sym.address:x}")

    def actuators(self) -> tuple[list[float], list[float]]:
        """The widths of the last complete pulse on each actuator pin (PA0..PA7), us, from
        the pin's edges in simulated cycles (servo 0..3, motor 0..3; 0.0: none for 40 ms)."""
        buf = self._ffi.new("double[8]")
        self._lib.avrs_pwm(self._core(), buf, 8)
        v = [float(x) for x in buf]
        return v[:4], v[4:]

    def ms5837(self, d1: int, d2: int, present: bool = True) -> None:
        """The raw D1, D2 the MS5837 on the TWI bus gives next, and whether it answers."""
        self._lib.avrs_ms5837(self._core(), int(d1) & 0xFFFFFF, int(d2) & 0xFFFFFF, 1 if present else 0)

    def inject_hang_at(self, address: int) -> None:
        """Harness: the instruction at flash byte address (an instruction boundary, e.g. from
        `avr-objdump -d`) becomes `rjmp .-2`: the code hangs when it gets there. The patch
        stays across resets; restore_flash() puts the original bytes back."""
        if address < 0 or address % 2:
            raise AvrError(f"0x{address:x} is not an instruction address (even, >= 0)")
        if self._lib.avrs_write_flash(self._core(), address, b"\xff\xcf", 2) < 0:
            raise AvrError(f"cannot patch flash at 0x{address:x}")

    def restore_flash(self, address: int, original: bytes) -> None:
        """Harness: writes original bytes back into flash at address (undoes inject_hang_at)."""
        if self._lib.avrs_write_flash(self._core(), address, bytes(original), len(original)) < 0:
            raise AvrError(f"cannot write flash at 0x{address:x}")

    def bootloader_clears_mcusr(self, on: bool = True) -> None:
        """Harness: from the next reset on, MCUSR reads 0 when the application starts, as
        the Mega's stk500v2 bootloader leaves it (it reads and clears MCUSR itself)."""
        self._lib.avrs_set_bootloader_clears_mcusr(self._core(), 1 if on else 0)

    def key_jumper(self, fitted: bool) -> None:
        """Harness: the key-clear jumper (PB0 = D53 to GND), read by the firmware at boot."""
        self._lib.avrs_key_jumper(self._core(), 1 if fitted else 0)

    def set_millis(self, ms: int) -> None:
        """Harness: moves the robot firmware's clock so that hal_millis() reads about ms (to
        the 20 ms tick; the firmware keeps its tick count in the variable `ticks`)."""
        sym = self.symbol("ticks")
        self.write_ram(sym.address, struct.pack("<I", (ms // 20) & 0xFFFFFFFF))

    def _stack_region(self) -> tuple[int, int]:
        """[first, last] data addresses between the end of .bss (_end) and __stack."""
        syms = self.symbols()
        if "_end" not in syms or "__stack" not in syms:
            raise AvrError(f"{self.elf_path} has no _end/__stack symbols")
        return syms["_end"].address, syms["__stack"].address

    def paint_stack(self, value: int = 0xA5) -> None:
        """Fills the free RAM from _end up to the stack pointer (inclusive: a push
        writes at SP, then decrements it) with value, for stack_high_water().
        Call it before the image runs (after load or reset): the paint is a
        harness-side write, not something the firmware does."""
        lo, hi = self._stack_region()
        sp = min(hi, int.from_bytes(self.read_ram(0x5D, 2), "little"))
        if sp >= lo:
            self.write_ram(lo, bytes([value]) * (sp - lo + 1))

    def stack_high_water(self, value: int = 0xA5) -> int:
        """Deepest stack use in bytes: __stack minus the lowest address between
        _end and __stack whose paint is gone, plus one. Works with paint_stack()
        or with a firmware that paints the region itself (pass its value; the
        robot image paints 0xC5 at boot)."""
        lo, hi = self._stack_region()
        ram = self.read_ram(lo, hi - lo + 1)
        still_painted = len(ram) - len(ram.lstrip(bytes([value])))
        return hi - (lo + still_painted) + 1

    def markers(self) -> list[tuple[int, int]]:
        """(cycle, value) of each GPIOR0 write since the last call, oldest first."""
        s = self._core()
        cyc = self._ffi.new("uint64_t[]", 4096)
        val = self._ffi.new("uint8_t[]", 4096)
        out: list[tuple[int, int]] = []
        while True:
            n = self._lib.avrs_markers(s, cyc, val, 4096)
            out.extend((int(cyc[k]), int(val[k])) for k in range(n))
            if n < 4096:
                return out

    def log(self) -> str:
        """simavr messages since the last call."""
        buf = self._ffi.new("char[]", self._lib.AVRS_LOG_MAX + 1)
        n = self._lib.avrs_log(self._core(), buf, len(buf))
        return bytes(self._ffi.buffer(buf, n)).decode(errors="replace")

    # ------------------------------------------------------------ symbols
    def symbols(self) -> dict[str, Symbol]:
        """The image's defined symbols (via avr-nm), data symbols in data-space addresses."""
        if self._symbols is None:
            self._symbols = read_symbols(self.elf_path)
        return self._symbols

    def symbol(self, name: str) -> Symbol:
        try:
            return self.symbols()[name]
        except KeyError:
            raise AvrError(f"no symbol {name!r} in {self.elf_path}") from None

    def read_symbol(self, name: str, n: int | None = None) -> bytes:
        """The bytes of a RAM variable (its ELF size unless n is given)."""
        sym = self.symbol(name)
        if sym.space != "data":
            raise AvrError(f"{name} is not in RAM ({sym.space})")
        return self.read_ram(sym.address, sym.size if n is None else n)


def _section_addresses(elf_path) -> dict[str, int]:
    """Section name -> address of a 32-bit little-endian ELF ({} if unreadable:
    the shim then reports what is wrong with the file)."""
    try:
        raw = Path(elf_path).read_bytes()
        if raw[:6] != b"\x7fELF\x01\x01":
            return {}
        shoff, = struct.unpack_from("<I", raw, 0x20)
        shentsize, shnum, shstrndx = struct.unpack_from("<HHH", raw, 0x2E)
        headers = [struct.unpack_from("<IIIIII", raw, shoff + k * shentsize)
                   for k in range(shnum)]
        strtab_off = headers[shstrndx][4]
        out = {}
        for name_off, _type, _flags, addr, _off, _size in headers:
            end = raw.index(b"\0", strtab_off + name_off)
            out[raw[strtab_off + name_off:end].decode(errors="replace")] = addr
        return out
    except (OSError, struct.error, IndexError, ValueError):
        return {}


def marker_spans(markers: list[tuple[int, int]], start: int = 1, end: int = 2) -> list[tuple[int, int]]:
    """(start cycle, cycles) of each span from a GPIOR0 write of `start` to the next write of
    `end` (the robot image writes 1 before and 2 after each 50 Hz core step)."""
    spans, t0 = [], None
    for cycle, value in markers:
        if value == start:
            t0 = cycle
        elif value == end and t0 is not None:
            spans.append((t0, cycle - t0))
            t0 = None
    return spans


def read_symbols(elf_path) -> dict[str, Symbol]:
    """Defined symbols of an AVR ELF via `avr-nm -S`."""
    nm = shutil.which("avr-nm")
    if nm is None:
        raise AvrError("avr-nm not found (install binutils-avr)")
    res = subprocess.run([nm, "-S", "--defined-only", str(elf_path)],
                         capture_output=True, text=True, timeout=30)
    if res.returncode != 0:
        raise AvrError(f"avr-nm {elf_path}: {res.stderr.strip()}")
    out: dict[str, Symbol] = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) == 4:
            addr_s, size_s, kind, name = parts
            size = int(size_s, 16)
        elif len(parts) == 3:
            addr_s, kind, name = parts
            size = 0
        else:
            continue
        addr = int(addr_s, 16)
        if kind in "aA" and addr < _DATA_BASE:
            space = "abs"
        elif _DATA_BASE <= addr < _EEPROM_BASE:
            space, addr = "data", addr - _DATA_BASE
        elif _EEPROM_BASE <= addr < _EEPROM_BASE + 0x10000:
            space, addr = "eeprom", addr - _EEPROM_BASE
        elif kind in "WwNn" and addr < 0x10000 and name.startswith("__"):
            space = "abs"   # linker-defined values such as __stack
        else:
            space = "flash"
        out[name] = Symbol(name, addr, size, kind, space)
    return out
