"""Run the native firmware build (the portable core on the native port) in simulated time.

    sim = NativeSim()               # power on, EEPROM erased
    port = sim.open_pty(0)          # /dev/pts/N bridged to USART0 (host link)
    sim.start(pace=1.0)             # background thread, paced to the wall clock
    ...                             # talk to `port` with pyserial / sur / pymavlink
    sim.stop()

The same surface as hil.backends.avr.AvrSim (feed/take/run_seconds/start/stop/reset/eeprom_*), so a
test can drive either the native build or the real AVR image. The native port keeps its
state in static C variables (it is the hardware): one NativeSim per process at a time.
Every method is safe to call from another thread while a background run is going.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import pty
import termios
import threading
import time
import tty

from hil.backends import native_build
from hil.link.uart_line import UartLine

__all__ = ["NativeSim", "NativeError", "load_module"]

EEPROM_SIZE = 4096
UARTS = 3
TAKE_BUF = 16384

_modules: dict[str, object] = {}
_owner: list["NativeSim"] = []


class NativeError(RuntimeError):
    """Anything the native runner cannot do."""


def load_module(variant: str | None = None):
    """The cffi module of the native build (built first when missing or stale).

    variant: 'plain' or 'asan'; default from the environment SUR_NATIVE_VARIANT, else plain.
    The asan variant needs the sanitizer runtimes preloaded (see the Makefile's test target).
    """
    variant = variant or os.environ.get("SUR_NATIVE_VARIANT", "plain")
    if variant not in _modules:
        so = native_build.build(variant)
        name = native_build.VARIANTS[variant]["module"]
        loader = importlib.machinery.ExtensionFileLoader(name, str(so))
        spec = importlib.util.spec_from_file_location(name, str(so), loader=loader)
        mod = importlib.util.module_from_spec(spec)
        loader.exec_module(mod)
        _modules[variant] = mod
    return _modules[variant]


class NativeSim:
    """The native firmware, powered on. erase: start with an erased (0xFF) EEPROM;
    eeprom: an image to load instead."""

    UARTS = UARTS

    def __init__(self, *, erase: bool = True, eeprom: bytes | None = None, variant: str | None = None):
        for other in _owner:
            other.close()
        mod = load_module(variant)
        self._ffi, self._lib = mod.ffi, mod.lib
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._ptys: dict[int, int] = {}      # uart -> master fd
        self._pty_names: dict[int, str] = {}
        self._slave_fds: list[int] = []
        self._lines: dict[int, UartLine] = {}  # uart -> the wire from a sender at its own rate
        self._take_buf = self._ffi.new("uint8_t[]", TAKE_BUF)
        self._pwm_buf = self._ffi.new("uint16_t[8]")
        self._lib.native_power_on(1 if erase else 0)
        if eeprom is not None:
            self.eeprom_write(eeprom)
            self._lib.native_reset(1)
        self._closed = False
        _owner.append(self)

    # ------------------------------------------------------------ lifecycle
    def close(self) -> None:
        if getattr(self, "_closed", True):
            return
        self.stop(raise_error=False)
        for fd in list(self._ptys.values()) + self._slave_fds:
            try:
                os.close(fd)
            except OSError:
                pass
        self._ptys.clear()
        self._slave_fds.clear()
        self._closed = True
        if self in _owner:
            _owner.remove(self)

    def __enter__(self) -> "NativeSim":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        with self._lock:
            return self._lib.native_time_us() / 1e6

    @property
    def resets(self) -> int:
        with self._lock:
            return int(self._lib.native_resets())

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _step(self, us: int) -> None:
        with self._lock:
            for u, fd in self._ptys.items():
                try:
                    data = os.read(fd, 4096)
                except (BlockingIOError, OSError):
                    data = b""
                if data:
                    self._lib.native_feed(u, data, len(data))
            self._lib.native_run_us(us)
            for u, fd in self._ptys.items():
                out = self._take(u)
                if out:
                    try:
                        os.write(fd, out)
                    except OSError:
                        pass  # nobody on the slave side: the bytes are lost, as on a cable

    def run_seconds(self, seconds: float, pace: float | None = None, step_s: float = 0.001) -> None:
        """Runs seconds of simulated time (pace as in AvrSim: None/0 unpaced, 1.0 real time)."""
        if self._thread is not None and self._thread.is_alive():
            raise NativeError("run_seconds() during a background run; stop() first")
        self._run(seconds, pace, step_s, None)

    def _run(self, seconds, pace, step_s, stop_event):
        step_us = max(1, round(step_s * 1e6))
        total_us = None if seconds is None else round(seconds * 1e6)
        done = 0
        if total_us is not None and not pace and stop_event is None and not self._ptys:
            # unpaced, nothing bridged: the same native_run_us calls without the per-call
            # pty polling and clock reads (the lock-step simulator's path)
            run_us = self._lib.native_run_us
            with self._lock:
                while done < total_us:
                    n = min(step_us, total_us - done)
                    run_us(n)
                    done += n
            return
        t0_wall, t0_sim = time.monotonic(), self.time_s
        while (total_us is None or done < total_us) and not (stop_event and stop_event.is_set()):
            n = step_us if total_us is None else min(step_us, total_us - done)
            self._step(n)
            done += n
            if pace:
                ahead = (self.time_s - t0_sim) / pace - (time.monotonic() - t0_wall)
                if ahead > 0:
                    time.sleep(ahead)

    def run_until(self, condition, timeout_s: float, step_s: float = 0.001) -> float:
        """Runs until condition() is true; returns the simulated seconds it took.
        Raises TimeoutError after timeout_s of simulated time."""
        start = self.time_s
        while not condition():
            if self.time_s - start >= timeout_s:
                raise TimeoutError(f"condition not met within {timeout_s} s of simulated time")
            self.run_seconds(step_s, step_s=step_s)
        return self.time_s - start

    def start(self, pace: float | None = 1.0, chunk_s: float = 0.001) -> None:
        """Runs in a background thread until stop()."""
        if self.running:
            raise NativeError("already running in the background")
        self._stop.clear()
        self._error = None

        def loop():
            try:
                self._run(None, pace, chunk_s, self._stop)
            except BaseException as exc:
                self._error = exc

        self._thread = threading.Thread(target=loop, name="native-sim", daemon=True)
        self._thread.start()

    def stop(self, raise_error: bool = True) -> None:
        t = self._thread
        if t is not None:
            self._stop.set()
            t.join()
            self._thread = None
        err, self._error = self._error, None
        if err is not None and raise_error:
            raise err

    def reset(self, cause: int = 2) -> None:
        """A reset (default cause: external reset pin): RAM and queues lost, EEPROM kept;
        an EEPROM write in progress is cut where it stands."""
        with self._lock:
            self._lib.native_reset(cause)

    # ------------------------------------------------------------ UARTs
    def _uart(self, i: int) -> int:
        if not 0 <= i < UARTS:
            raise NativeError(f"no UART {i} (the native port has USART0..2)")
        return i

    def uart_baud(self, i: int) -> float:
        """The rate USART i runs at now (from the firmware's divider), baud."""
        with self._lock:
            return float(self._lib.native_uart_baud(self._uart(i)))

    def set_peer_baud(self, i: int, baud: float | None, seed: int = 0) -> None:
        """The real rate of the device sending into USART i (None: the same as the robot's).
        Bytes fed are then received as the USART's sampling of the sender's bits makes them
        (hil.link.uart_line): garbled or lost when the rates disagree too much."""
        with self._lock:
            if baud is None:
                self._lines.pop(self._uart(i), None)
                self._lib.native_wire_baud(i, 0)
            else:
                self._lines[self._uart(i)] = UartLine(float(baud), self.uart_baud(i), seed=seed)
                self._lib.native_wire_baud(i, int(round(baud)))

    def actuators(self) -> tuple[list[float], list[float]]:
        """The pulse widths the firmware drives now, us (servo 0..3, motor 0..3; 0.0: none)."""
        buf = self._pwm_buf
        with self._lock:
            self._lib.native_pwm(buf)
            v = [float(x) for x in self._ffi.unpack(buf, 8)]
        return v[:4], v[4:]

    def ms5837(self, d1: int, d2: int, present: bool = True) -> None:
        """The raw D1, D2 the MS5837's next conversions give, and whether it answers."""
        with self._lock:
            self._lib.native_ms5837(int(d1) & 0xFFFFFF, int(d2) & 0xFFFFFF, 1 if present else 0)

    def inject_hang(self) -> None:
        """The main loop stops; the port's watchdog model resets 128 ms after its last pass."""
        with self._lock:
            self._lib.native_hang()

    def key_jumper(self, fitted: bool) -> None:
        """The key-clear jumper (hal_key_jumper), read by the firmware at its next boot."""
        with self._lock:
            self._lib.native_key_jumper(1 if fitted else 0)

    def set_millis(self, ms: int) -> None:
        """Harness: the firmware's hal_millis() reads ms now (to test the 2^32 ms wrap)."""
        with self._lock:
            self._lib.native_set_millis(ms & 0xFFFFFFFF)

    def eeprom_cut(self, after_bytes: int, tear: str = "none") -> None:
        """Harness: the power fails while the EEPROM byte after_bytes bytes from now is
        programmed; tear says what it holds then: 'none' (intact), 'erased' (0xFF), 'half'
        (high nibble programmed, low nibble still erased). The firmware powers on again."""
        modes = {"none": self._lib.NATIVE_TEAR_NONE, "erased": self._lib.NATIVE_TEAR_ERASED,
                 "half": self._lib.NATIVE_TEAR_HALF}
        with self._lock:
            self._lib.native_eeprom_cut(int(after_bytes), modes[tear])

    def feed(self, i: int, data: bytes) -> None:
        data = bytes(data)
        with self._lock:
            line = self._lines.get(self._uart(i))
            if line is not None:
                line.rx_baud = self.uart_baud(i)
                data, fe = line.carry_fe(data)
                n = self._lib.native_feed_fe(i, data, fe, len(data))
            else:
                n = self._lib.native_feed(self._uart(i), data, len(data))
        if n != len(data):
            raise NativeError(f"UART{i} wire full: took {n} of {len(data)} bytes")

    def _take(self, i: int) -> bytes:
        buf = self._take_buf                  # one buffer, reused (callers hold the lock)
        n = self._lib.native_take(i, buf, TAKE_BUF)
        return self._ffi.buffer(buf, n)[:] if n else b""

    def take(self, i: int) -> bytes:
        """Bytes USART i sent since the last take (empty for a pty-bridged UART)."""
        with self._lock:
            return self._take(self._uart(i))

    def rx_lost(self, i: int) -> int:
        with self._lock:
            return int(self._lib.native_rx_lost(self._uart(i)))

    def open_pty(self, i: int = 0) -> str:
        """Bridges USART i to a new pty in raw mode; returns the slave path."""
        self._uart(i)
        if i in self._pty_names:
            return self._pty_names[i]
        master, slave = pty.openpty()
        tty.setraw(slave, termios.TCSANOW)
        os.set_blocking(master, False)
        name = os.ttyname(slave)
        with self._lock:
            self._ptys[i] = master
        self._slave_fds.append(slave)  # kept open so the master never sees EIO between clients
        self._pty_names[i] = name
        return name

    # ------------------------------------------------------------ EEPROM
    def eeprom_read(self, offset: int = 0, n: int | None = None) -> bytes:
        n = EEPROM_SIZE - offset if n is None else n
        if offset < 0 or n <= 0 or offset + n > EEPROM_SIZE:
            raise NativeError(f"EEPROM read {offset}+{n} outside 0..{EEPROM_SIZE}")
        buf = self._ffi.new("uint8_t[]", EEPROM_SIZE)
        with self._lock:
            self._lib.native_eeprom_get(buf)
        return bytes(self._ffi.buffer(buf, EEPROM_SIZE))[offset:offset + n]

    def eeprom_write(self, data: bytes, offset: int = 0) -> None:
        data = bytes(data)
        if offset < 0 or not data or offset + len(data) > EEPROM_SIZE:
            raise NativeError(f"EEPROM write {offset}+{len(data)} outside 0..{EEPROM_SIZE}")
        with self._lock:
            img = bytearray(self.eeprom_read())
            img[offset:offset + len(data)] = data
            self._lib.native_eeprom_set(bytes(img))

    @property
    def eeprom_pending(self) -> int:
        with self._lock:
            return int(self._lib.native_eeprom_pending())
