"""A faulty serial link between the host tool and a simulated robot: bytes dropped, single
bits flipped, bytes duplicated and bytes delayed, each with a probability, seeded.

    f = FaultFilter(Faults(drop=0.01, flip=0.001), seed=1)
    f.push(data, now_s); out = f.pull(now_s)        # a byte-stream filter in any clock

    ser = SimSerial(robot, up=Faults(drop=0.01), down=Faults(drop=0.01), seed=1)
    link = Link.from_serial(ser, clock=ser.clock)   # sur's Link, in the robot's simulated time

    with FaultyPty(robot, up=..., down=..., seed=1) as port:   # /dev/pts/N for `sur upload`
        subprocess.run(["sur", "upload", "m.waypoints", "--port", port])

A delayed byte holds back the bytes behind it (a serial line keeps order); a flip changes
one bit, chosen uniformly; a duplicate arrives right after the original. "up" is host ->
robot (the robot's USART0 receiver), "down" robot -> host.
"""

from __future__ import annotations

import collections
import os
import pty
import random
import select
import termios
import threading
import time
import tty
from dataclasses import dataclass

__all__ = ["Faults", "FaultFilter", "SimSerial", "FaultyPty"]


@dataclass(frozen=True)
class Faults:
    """Per-byte probabilities (0..1) and the delay of a delayed byte, seconds."""

    drop: float = 0.0
    flip: float = 0.0
    dup: float = 0.0
    delay: float = 0.0
    delay_s: float = 0.0

    def __post_init__(self):
        for name in ("drop", "flip", "dup", "delay"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"Faults.{name} = {p} is not a probability in 0..1")
        if self.delay_s < 0:
            raise ValueError(f"Faults.delay_s = {self.delay_s} must be >= 0")


class FaultFilter:
    """The faults applied to a byte stream, in order; counts what it did."""

    def __init__(self, faults: Faults | None = None, seed: int = 0):
        self.faults = faults or Faults()
        self.rng = random.Random(seed)
        self._queue: collections.deque = collections.deque()  # (release time, byte)
        self._last_release = float("-inf")
        self.counts = collections.Counter()

    def push(self, data: bytes, now: float) -> None:
        f, rng = self.faults, self.rng
        for b in bytes(data):
            self.counts["in"] += 1
            if f.drop and rng.random() < f.drop:
                self.counts["dropped"] += 1
                continue
            if f.flip and rng.random() < f.flip:
                b ^= 1 << rng.randrange(8)
                self.counts["flipped"] += 1
            copies = 2 if f.dup and rng.random() < f.dup else 1
            if copies == 2:
                self.counts["duplicated"] += 1
            release = now
            if f.delay and rng.random() < f.delay:
                release = now + f.delay_s
                self.counts["delayed"] += 1
            release = max(release, self._last_release)
            self._last_release = release
            for _ in range(copies):
                self._queue.append((release, b))

    def pull(self, now: float) -> bytes:
        out = bytearray()
        while self._queue and self._queue[0][0] <= now:
            out.append(self._queue.popleft()[1])
        self.counts["out"] += len(out)
        return bytes(out)

    def pending(self) -> int:
        return len(self._queue)


class SimSerial:
    """A serial-like object (read/write/in_waiting/flush/close) on a simulated robot's
    USART0, through fault filters, in the robot's simulated time: read() lets slice_s of
    simulated time pass when nothing is waiting. Give ``clock`` to Link.from_serial."""

    def __init__(self, robot, up: Faults | None = None, down: Faults | None = None, seed: int = 0,
                 slice_s: float = 0.002, uart: int = 0):
        self.robot = robot
        self.uart = uart
        self.up = FaultFilter(up, seed * 2 + 1)
        self.down = FaultFilter(down, seed * 2 + 2)
        self.slice_s = slice_s
        self._rx = bytearray()
        self.name = f"sim://uart{uart}"
        self.timeout = slice_s

    def clock(self) -> float:
        return self.robot.time_s

    def _move(self) -> None:
        now = self.robot.time_s
        up = self.up.pull(now)
        if up:
            self.robot.feed(self.uart, up)
        self.down.push(self.robot.take(self.uart), now)
        self._rx += self.down.pull(now)

    def write(self, data: bytes) -> int:
        self.up.push(data, self.robot.time_s)
        self._move()
        return len(data)

    @property
    def in_waiting(self) -> int:
        self._move()
        return len(self._rx)

    def read(self, n: int = 1) -> bytes:
        self._move()
        if not self._rx:
            self.robot.run_seconds(self.slice_s)
            self._move()
        out, self._rx = bytes(self._rx[:n]), self._rx[n:]
        return out

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass


class FaultyPty:
    """A pty whose other end is the robot's USART0 through fault filters; the robot runs in
    a background thread, paced to the wall clock (a person's `sur` is on the pty). Use as a
    context manager; the value is the pty's path."""

    def __init__(self, robot, up: Faults | None = None, down: Faults | None = None, seed: int = 0,
                 step_s: float = 0.002, pace: float = 1.0):
        self.robot = robot
        self.up = FaultFilter(up, seed * 2 + 1)
        self.down = FaultFilter(down, seed * 2 + 2)
        self.step_s = step_s
        self.pace = pace
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self._master, self._slave = pty.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)

    def _loop(self) -> None:
        r = self.robot
        t0_wall, t0_sim = time.monotonic(), r.time_s
        try:
            while not self._stop.is_set():
                try:
                    data = os.read(self._master, 4096)
                except (BlockingIOError, OSError):
                    data = b""
                if data:
                    self.up.push(data, r.time_s)
                fed = self.up.pull(r.time_s)
                if fed:
                    r.feed(0, fed)
                r.run_seconds(self.step_s)
                self.down.push(r.take(0), r.time_s)
                out = self.down.pull(r.time_s)
                if out:
                    try:
                        os.write(self._master, out)
                    except OSError:
                        pass
                ahead = (r.time_s - t0_sim) / self.pace - (time.monotonic() - t0_wall)
                if ahead > 0:
                    select.select([self._master], [], [], ahead)
        except BaseException as e:  # reported by stop()
            self.error = e

    def start(self) -> str:
        self._thread = threading.Thread(target=self._loop, name="faulty-pty", daemon=True)
        self._thread.start()
        return self.port

    def stop(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.error is not None:
            raise self.error

    def __enter__(self) -> str:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
