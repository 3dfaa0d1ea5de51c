"""A MAVLink 2 link to the robot over anything pyserial's ``serial_for_url`` opens.

    with Link("/dev/ttyUSB0") as link:          # or /dev/pts/N, loop://, socket://host:port
        hb = link.wait_heartbeat(3.0)
        link.send(link.mav.MAVLink_mission_request_list_message(...))
        msg = link.recv({"MISSION_COUNT"}, timeout_s=1.5)

We are a ground station: system id 255, component id 190 (MAV_COMP_ID_MISSIONPLANNER).
Every message from our own system id is ignored, so the echo of ``loop://`` or of a
half-duplex adapter never passes for an answer, and so is any message addressed to another
system (``target_system`` neither 0 nor ours) or to another component of ours
(``target_component`` neither 0 nor ours). The link never prints; it raises
:class:`~sur.errors.LinkError` when the port fails and returns ``None`` from :meth:`recv`
when nothing matching arrived in time.

Opening without a reset: an Arduino Mega resets when its USB port's DTR line is raised
(the 16U2 drives RESET through a 100 nF capacitor). ``Link(url, reset=False)`` configures
the port with DTR and RTS low *before* it is opened, which pyserial applies at open; that
is enough on Windows and on adapters whose driver leaves the lines alone, but a Linux tty
open raises DTR and RTS itself before user space can clear them, so the board may still
reset. :meth:`Link.boot_info` tells afterwards, from the robot's SUR_STATUS
(``time_boot_ms``, ``reset_cause``), whether it booted when the port opened.
"""

from __future__ import annotations

import collections
import os
import stat
import struct
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Callable, Iterable

import serial

from . import dialect
from .errors import LinkError, LinkTimeout

GCS_SYSID = 255
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER
DEFAULT_BAUD = 115200
READ_SLICE_S = 0.02  # how long one serial read may block while waiting for an answer
FRESH_BOOT_S = 1.0  # a robot up less than this when the port opened booted because it opened

#: SUR_STATUS.reset_cause bits (the ATmega2560's MCUSR flags)
RESET_CAUSES = ((0, "power-on"), (1, "external reset (RESET pin: DTR or the reset button)"),
                (2, "brown-out"), (3, "watchdog"))


def dtr_applies(url: str) -> bool:
    """True when ``url`` is a plain serial device whose DTR line can reset a board: not a
    pyserial URL (``loop://``, ``socket://``, ...) and not a pseudo-terminal (/dev/pts/N)."""
    if "://" in url:
        return False
    real = os.path.realpath(url)
    if real.startswith("/dev/pts/") or real == "/dev/ptmx":
        return False
    try:
        st = os.stat(real)
    except OSError:
        return True  # e.g. COM3 on Windows
    if stat.S_ISCHR(st.st_mode) and 136 <= os.major(st.st_rdev) <= 143:  # Unix98 pty slaves
        return False
    return True


class Framer:
    """MAVLink 1 and 2 frames out of a byte stream, for a lossy line.

    pymavlink's parser (robust mode included) takes a frame's declared length of bytes and
    drops them all when the CRC fails; after a lost byte those include the start of the next
    frame, so one lost byte costs two frames, and the retry that follows a lost answer is the
    frame that gets eaten. And it decodes a frame of an unknown message id without any CRC
    check (it cannot know the CRC_EXTRA), so a flipped id or length byte passes as an
    "UNKNOWN" message up to 267 bytes long that swallows the good frames behind it. This
    framer accepts only ids of the dialect, with a length that the message can have (a
    flipped length byte must not make it wait for 255 bytes while answers queue behind) and
    a good CRC; after a bad frame it drops only its first byte and looks for the next start
    marker from there.
    """

    _STX2, _STX1 = 0xFD, 0xFE

    def __init__(self, mav, mav_error: type[Exception], mavlink_map: dict):
        """mav: a dialect's MAVLink object (its decode() checks the CRC of known ids);
        mav_error: the dialect's MAVError; mavlink_map: its id -> message class table."""
        self.mav = mav
        self._max_len = {i: cls.unpacker.size for i, cls in mavlink_map.items()}
        self._errors = (mav_error, struct.error, ValueError, IndexError, TypeError)
        self.buf = bytearray()
        self.bad_frames = 0
        self.signed_in = 0          # MAVLink 2 frames with a signature (good or not)
        self.refused_unsigned = 0   # dropped: unsigned while we check signatures
        self.refused_signature = 0  # dropped: a signature that is not ours, or a replay

    def feed(self, data: bytes) -> list:
        self.buf += data
        out = []
        buf = self.buf
        while True:
            starts = [i for i in (buf.find(self._STX2), buf.find(self._STX1)) if i >= 0]
            if not starts:
                buf.clear()
                return out
            del buf[:min(starts)]
            if len(buf) < 3:
                return out
            if buf[0] == self._STX2:
                if len(buf) < 10:
                    return out
                n = 12 + buf[1] + (13 if buf[2] & 0x01 else 0)
                msgid = buf[7] | buf[8] << 8 | buf[9] << 16
            else:
                if len(buf) < 6:
                    return out
                n = 8 + buf[1]
                msgid = buf[5]
            if buf[1] > self._max_len.get(msgid, -1):  # unknown id, or longer than it can be
                self.bad_frames += 1
                del buf[:1]
                continue
            if len(buf) < n:
                return out
            signed = buf[0] == self._STX2 and bool(buf[2] & 0x01)
            try:
                msg = self.mav.decode(bytearray(buf[:n]))
            except self._errors as e:
                if "signature" in str(e):  # pymavlink: "Invalid signature" (key set, frame not ours)
                    if signed:
                        self.refused_signature += 1
                    else:
                        self.refused_unsigned += 1
                    self.signed_in += signed
                    del buf[:n]
                    continue
                self.bad_frames += 1
                del buf[:1]
                continue
            self.signed_in += signed
            del buf[:n]
            out.append(msg)


@dataclass(frozen=True)
class BootInfo:
    """What the robot's first SUR_STATUS after opening says about its last boot."""

    uptime_at_open_s: float  #: the robot's time since boot when the port opened (< 0: booted after)
    reset_cause: int  #: SUR_STATUS.reset_cause (MCUSR bits)

    @property
    def fresh(self) -> bool:
        """The robot booted when (or just before) the port was opened."""
        return self.uptime_at_open_s < FRESH_BOOT_S

    @property
    def cause(self) -> str:
        names = [name for bit, name in RESET_CAUSES if self.reset_cause >> bit & 1]
        return ", ".join(names) if names else f"not recorded (reset_cause {self.reset_cause})"


class Link:
    """One open port, one MAVLink parser, one target system.

    ``target_system`` / ``target_component`` are None until :meth:`wait_heartbeat` has seen
    the robot (or the caller sets them).
    """

    def __init__(self, url: str, baudrate: int = DEFAULT_BAUD, *, reset: bool = True,
                 mav: ModuleType | None = None, sysid: int = GCS_SYSID, compid: int = GCS_COMPID):
        """Open ``url``. With ``reset=False`` DTR and RTS are set low before the port is
        opened (see the module docstring for what that can and cannot prevent)."""
        try:
            ser = serial.serial_for_url(url, baudrate=baudrate, timeout=READ_SLICE_S, write_timeout=2.0,
                                        do_not_open=True)
            if not reset:
                ser.dtr = False
                ser.rts = False
            ser.open()
        except (serial.SerialException, OSError, ValueError) as e:
            raise LinkError(_open_error(url, e)) from None
        self._setup(ser, url, mav, sysid, compid)
        self.reset = reset
        self.dtr_applies = dtr_applies(url)

    @classmethod
    def from_serial(cls, ser, *, name: str | None = None, mav: ModuleType | None = None,
                    sysid: int = GCS_SYSID, compid: int = GCS_COMPID,
                    clock: Callable[[], float] | None = None) -> "Link":
        """Wrap an already open serial-like object: ``read(n) -> bytes`` that returns within
        a short timeout, ``write(bytes)``, optionally ``in_waiting``, ``flush()``, ``close()``.
        :meth:`close` closes it. ``clock`` (default ``time.monotonic``) is what timeouts are
        measured on: a simulated robot's clock makes a whole session run in simulated time."""
        link = cls.__new__(cls)
        link._setup(ser, name or getattr(ser, "name", None) or getattr(ser, "port", None) or repr(ser),
                    mav, sysid, compid, clock)
        return link

    def _setup(self, ser, name, mav, sysid, compid, clock=None):
        self.clock = clock or time.monotonic
        self.ser = ser
        self.name = str(name)
        self.dialect = mav if mav is not None else dialect.load()
        self.mav = self.dialect.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True  # bad CRC or unknown ids become BAD_DATA, not exceptions
        self._framer = Framer(self.mav, self.dialect.MAVError, self.dialect.mavlink_map)  # what the port's bytes are parsed with
        self.sysid = sysid
        self.compid = compid
        self.target_system: int | None = None
        self.target_component: int | None = None
        self.heartbeat = None  # the robot's last HEARTBEAT seen by wait_heartbeat
        self._pending: collections.deque = collections.deque()
        self.bytes_in = 0
        self.bytes_out = 0
        self.reset = True
        self.dtr_applies = False
        self.opened_at = self.clock()
        self.first_status = None  # (SUR_STATUS, monotonic time) of the robot's first status
        self._listeners: list[Callable[[object], None]] = []

    # ------------------------------------------------------------------ signing
    def setup_signing(self, key: bytes, *, timestamp: int | None = None, link_id: int = 0,
                      allow_unsigned: bool = False) -> None:
        """MAVLink 2 signing with ``key`` (32 bytes, sur.keys): every frame we send is signed
        (timestamp: 10 us units since 2015, default now; it only moves forward), and the
        robot's frames must carry a good signature (pymavlink's check; unsigned ones pass only
        with ``allow_unsigned``). Our timestamp follows the robot's signed frames."""
        from .keys import KEY_BYTES, timestamp_now
        if len(key) != KEY_BYTES:
            raise ValueError(f"a signing key is {KEY_BYTES} bytes, got {len(key)}")
        sg = self.mav.signing
        sg.secret_key = bytes(key)
        sg.sign_outgoing = True
        sg.link_id = link_id
        sg.timestamp = max(timestamp_now() if timestamp is None else timestamp, sg.timestamp or 0)
        sg.allow_unsigned_callback = (lambda mav, msgid: True) if allow_unsigned else None

    def disable_signing(self) -> None:
        sg = self.mav.signing
        sg.secret_key = None
        sg.sign_outgoing = False
        sg.allow_unsigned_callback = None

    @property
    def signing(self) -> bool:
        return self.mav.signing.secret_key is not None

    def robot_signs_without_our_key(self) -> bool:
        """The robot's frames are signed with a key we do not have (or we have none)."""
        f = self._framer
        return f.refused_signature > 0 or (not self.signing and f.signed_in > 0)

    def signing_hint(self) -> str:
        """Why the robot may be ignoring us, from what its frames showed; "" when nothing
        points at signing."""
        f = self._framer
        if not self.signing and f.signed_in:
            return "the robot signs its frames: its signing key is set; try --key FILE"
        if self.signing and f.refused_signature:
            return (f"{f.refused_signature} of the robot's frames were signed with another key: "
                    "is --key the robot's key?")
        if self.signing and f.refused_unsigned:
            return "the robot's frames are not signed: it has no key (install one with `sur key install`)"
        return ""

    def add_listener(self, fn: Callable[[object], None]) -> None:
        """Call ``fn(msg)`` with every packet parsed from the port (before any filtering,
        bad data excepted), e.g. to record a .tlog."""
        self._listeners.append(fn)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        ser, self.ser = getattr(self, "ser", None), None
        if ser is not None:
            try:
                ser.close()
            except Exception:
                pass

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ sending
    def send(self, msg) -> None:
        """Pack ``msg`` (a dialect ``MAVLink_*_message``) as MAVLink 2 from us and write it."""
        if self.ser is None:
            raise LinkError(f"{self.name}: link is closed")
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        try:
            self.ser.write(buf)
            flush = getattr(self.ser, "flush", None)
            if flush is not None:
                flush()
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"{self.name}: write failed: {e}") from None
        self.bytes_out += len(buf)

    # ------------------------------------------------------------------ receiving
    def _read_some(self) -> None:
        """Read what is there (blocking at most about READ_SLICE_S) and parse it."""
        try:
            n = getattr(self.ser, "in_waiting", 0) or 1
            data = self.ser.read(n)
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"{self.name}: read failed: {e}") from None
        if not data:
            return
        self.bytes_in += len(data)
        msgs = self._framer.feed(data)
        if not msgs:
            return
        now = self.clock()
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                continue
            for fn in self._listeners:
                fn(msg)
            if self.first_status is None and msg.get_type() == "SUR_STATUS" and self._from_robot(msg):
                self.first_status = (msg, now)
        self._pending.extend(msgs)

    def _from_robot(self, msg) -> bool:
        if msg.get_type() == "BAD_DATA":
            return False
        src = msg.get_srcSystem()
        if src == self.sysid:
            return False
        if self.target_system is not None and src != self.target_system:
            return False
        to = getattr(msg, "target_system", None)
        if to is not None and to not in (0, self.sysid):
            return False
        comp = getattr(msg, "target_component", None)
        if comp is not None and comp not in (0, self.compid):
            return False
        return True

    def recv(self, types: str | Iterable[str] | None, timeout_s: float,
             pred: Callable[[object], bool] | None = None):
        """The first message of one of ``types`` (names like ``"MISSION_ACK"``; None: any)
        from the robot that satisfies ``pred``, or None after ``timeout_s`` seconds.

        Messages that do not match are consumed and dropped.
        """
        if self.ser is None:
            raise LinkError(f"{self.name}: link is closed")
        wanted = None if types is None else {types} if isinstance(types, str) else set(types)
        deadline = self.clock() + timeout_s
        while True:
            while self._pending:
                msg = self._pending.popleft()
                if (wanted is None or msg.get_type() in wanted) and self._from_robot(msg) \
                        and (pred is None or pred(msg)):
                    return msg
            if self.clock() >= deadline:
                return None
            self._read_some()

    def wait_heartbeat(self, timeout_s: float):
        """Wait for a HEARTBEAT of a vehicle (not a ground station) and take its system and
        component id as the target. Raises :class:`LinkTimeout` when none arrives."""
        gcs = self.dialect.MAV_TYPE_GCS
        hb = None
        deadline = self.clock() + timeout_s
        while hb is None:
            left = deadline - self.clock()
            if left <= 0:
                break
            if self.signing and self._framer.refused_signature:
                # The robot signs, but not so that we take it: after a power-off its timestamp
                # is behind ours (pymavlink refuses a new stream a minute behind). A signed
                # read-only request brings it ours (not a HEARTBEAT, which would make us a
                # ground station for its host-link failsafe).
                self.send(self.dialect.MAVLink_param_request_read_message(0, 0, b"", 0))
            hb = self.recv("HEARTBEAT", min(left, 0.5) if self.signing else left, pred=lambda m: m.type != gcs)
        if hb is None:
            hint = self.signing_hint()
            raise LinkTimeout(f"{self.name}: timeout: no HEARTBEAT from the robot within {timeout_s:g} s "
                              + (f"({hint})" if hint else "(is it powered, on this port, at this baud rate?)"))
        self.target_system = hb.get_srcSystem()
        self.target_component = hb.get_srcComponent()
        self.heartbeat = hb
        return hb

    def boot_info(self, wait_s: float = 0.0) -> BootInfo | None:
        """When the robot last booted, relative to our opening of the port, from its first
        SUR_STATUS; None when none arrived (after waiting up to ``wait_s`` for one; messages
        other than SUR_STATUS that arrive while waiting are dropped)."""
        if self.first_status is None and wait_s > 0:
            self.recv("SUR_STATUS", wait_s)
        if self.first_status is None:
            return None
        msg, t_rx = self.first_status
        return BootInfo(uptime_at_open_s=msg.time_boot_ms / 1000.0 - (t_rx - self.opened_at),
                        reset_cause=msg.reset_cause)


def _open_error(url: str, e: Exception) -> str:
    text = str(e)
    errno = getattr(e, "errno", None)
    if errno == 2 or "No such file" in text:
        return f"cannot open {url}: no such port"
    if errno == 13 or "Permission denied" in text:
        return f"cannot open {url}: permission denied (are you in the dialout group?)"
    if errno == 16 or "busy" in text.lower():
        return f"cannot open {url}: port busy (another program has it open)"
    if "Connection refused" in text:
        return f"cannot open {url}: connection refused"
    return f"cannot open {url}: {text}"
