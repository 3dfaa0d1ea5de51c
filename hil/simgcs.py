"""A ground station that lives in simulated time, for tests that need exact control of when
things happen (a reset in the middle of an upload, a burst of garbage between two frames).

It talks to a robot backend (hil.backends.native.NativeSim or hil.backends.avr.AvrSim) through the robot's
USART0 bytes: feed() to send, take() to receive, run_seconds() to let simulated time pass.
It is deliberately independent of sur.mission: the tests of sur go through a pty like a
person would, this one checks the firmware's side of the protocol message by message.
"""

from __future__ import annotations

import random
import struct

from sur import dialect

mavlink = dialect.load()


class SimGcs:
    def __init__(self, robot, sysid: int = 255, compid: int = 190, step_s: float = 0.002,
                 shared_with: "SimGcs | None" = None, imu: bool = False):
        """shared_with: another ground station on the same link (a second client of the same
        serial line): both see everything the robot sends. imu: the robot lies still and
        level with its JY901 talking (acceleration, rate and angle packets at 50 Hz on USART2,
        as hil.sensors.jy901 makes them), so that a mission can start; the depth sensor is
        the backend's MS5837, always there."""
        self.robot = robot
        self._imu_next = 0.0 if imu else None
        self._stations = shared_with._stations if shared_with is not None else []
        self._stations.append(self)
        self.tx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.tx.robust_parsing = True
        self.rx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.rx.robust_parsing = True
        self.step_s = step_s
        self.inbox: list = []
        self.bytes_up = 0    # bytes put on the robot's USART0
        self.bytes_down = 0  # bytes taken from it

    def sign(self, key: bytes | None, link_id: int = 0, timestamp: int | None = None,
             allow_unsigned: bool = False) -> None:
        """MAVLink 2 signing with pymavlink's implementation: what this station sends is
        signed with key (32 bytes) on stream link_id from timestamp (10 us since 2015;
        default: now), and the robot's frames must carry good signatures (unless
        allow_unsigned). The sender and the parser share one signing state, so the timestamp
        follows the robot's, as in mavutil. key None: back to unsigned."""
        sg = self.tx.signing
        if key is None:
            sg.secret_key, sg.sign_outgoing, sg.allow_unsigned_callback = None, False, None
        else:
            sg.secret_key, sg.sign_outgoing, sg.link_id = bytes(key), True, link_id
            sg.timestamp = signing_now() if timestamp is None else timestamp
            sg.allow_unsigned_callback = (lambda mav, msgid: True) if allow_unsigned else None
        self.rx.signing = sg

    # ---- bytes and messages
    def send(self, msg) -> None:
        self.send_raw(msg.pack(self.tx))

    def send_raw(self, data: bytes) -> None:
        self.bytes_up += len(data)
        self.robot.feed(0, data)

    def _pump(self) -> None:
        if self._imu_next is not None and self.robot.time_s >= self._imu_next:
            self._imu_next = self.robot.time_s + 0.02
            self.robot.feed(2, _IMU_AT_REST)
        data = self.robot.take(0)
        self.bytes_down += len(data)
        if data:
            for m in self.rx.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    for st in self._stations:
                        st.inbox.append(m)

    def run(self, seconds: float) -> None:
        """Lets simulated time pass, collecting what the robot sends."""
        t_end = self.robot.time_s + seconds
        while self.robot.time_s < t_end - 1e-9:
            before = self.robot.time_s
            self.robot.run_seconds(min(self.step_s, t_end - self.robot.time_s))
            self._pump()
            if self.robot.time_s == before:
                break  # less than one clock cycle left (the AVR image runs whole cycles)

    def recv(self, types, timeout_s: float = 2.0, pred=None):
        """The first message of one of types (oldest first) within timeout_s of simulated
        time, or None."""
        types = {types} if isinstance(types, str) else set(types)
        t_end = self.robot.time_s + timeout_s
        while True:
            for i, m in enumerate(self.inbox):
                if m.get_type() in types and (pred is None or pred(m)):
                    del self.inbox[i]
                    return m
            if self.robot.time_s >= t_end:
                return None
            self.robot.run_seconds(self.step_s)
            self._pump()

    def drain(self) -> None:
        self._pump()
        self.inbox.clear()

    # ---- the mission protocol, GCS side, minimal and strict
    def upload(self, items, timeout_s: float = 3.0) -> int:
        """Uploads [(x, y, z), ...] or encoded MISSION_ITEM_INT argument dicts; returns the
        MAV_MISSION_RESULT of the final ACK (or raises AssertionError on silence)."""
        self.drain()
        self.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
        while True:
            m = self.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s)
            assert m is not None, "robot went silent during upload"
            if m.get_type() == "MISSION_ACK":
                return m.type
            self.send(item_int(m.seq, items[m.seq]))

    @staticmethod
    def tx_param_set(name: str, value: float):
        """PARAM_SET of a robot parameter (REAL32)."""
        return mavlink.MAVLink_param_set_message(1, 1, name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32)

    def silent_upload(self, count: int, timeout_s: float = 3.0):
        """Announces count items and never sends one: (the times of the robot's requests
        after the MISSION_COUNT, in s, and its final MISSION_ACK)."""
        self.send(mavlink.MAVLink_mission_count_message(1, 1, count, 0))
        t0 = self.robot.time_s
        reqs = []
        while True:
            m = self.recv(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s)
            assert m is not None, "robot went silent during upload"
            if m.get_type() == "MISSION_ACK":
                return reqs, m, self.robot.time_s - t0
            reqs.append(self.robot.time_s - t0)

    def download(self, timeout_s: float = 2.0) -> list[tuple]:
        """The stored mission as [(seq, frame, command, p1, p2, p3, p4, x, y, z, autocontinue)]."""
        self.drain()
        for _ in range(3):  # as a real GCS: the request again when the answer does not come
            self.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))
            c = self.recv("MISSION_COUNT", timeout_s / 3)
            if c is not None:
                break
        assert c is not None, "no MISSION_COUNT"
        out = []
        for seq in range(c.count):
            for _ in range(3):  # the request again when the item does not come, as a GCS does
                self.send(mavlink.MAVLink_mission_request_int_message(1, 1, seq, 0))
                it = self.recv("MISSION_ITEM_INT", timeout_s / 3, pred=lambda m, s=seq: m.seq == s)
                if it is not None:
                    break
            assert it is not None, f"no MISSION_ITEM_INT {seq}"
            out.append(item_tuple(it))
        self.send(mavlink.MAVLink_mission_ack_message(1, 1, 0, 0))
        return out


def signing_now() -> int:
    """MAVLink 2 signing's timestamp now: 10 us units since 2015-01-01 UTC (as mavutil)."""
    import time
    return int((time.time() - 1420070400) * 100_000)


def _imu_at_rest() -> bytes:
    from hil.sensors.jy901 import packet
    one_g = round(1.0 / 16 * 32768)  # the board's Z up reads +1 g at rest
    return packet(0x51, [0, 0, one_g, 2000]) + packet(0x52, [0, 0, 0, 2000]) + packet(0x53, [0, 0, 0, 0])


_IMU_AT_REST = _imu_at_rest()


def pool_points(n: int, seed: int) -> list[tuple[float, float, float]]:
    """n random (x, y, z) inside the paper's pool (the default work volume, 3.0 x 2.0 x 0.6 m)
    at the wire's 0.1 mm resolution, so they come back from the robot identical."""
    rng = random.Random(seed)
    return [(rng.randrange(0, 30001) / 1e4, rng.randrange(0, 20001) / 1e4, rng.randrange(0, 6001) / 1e4)
            for _ in range(n)]


def _f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


def expect_items(items) -> list[tuple]:
    """What a download returns for uploaded (x, y, z) items: x, y exact in 0.1 mm, z the
    same float32 that went up, default params, autocontinue (see :func:`item_tuple`)."""
    return [(i, 1, 16, 0.0, 0.0, 0.0, 0.0, round(x * 1e4), round(y * 1e4), _f32(z), 1)
            for i, (x, y, z) in enumerate(items)]


def item_int(seq: int, item) -> object:
    """MISSION_ITEM_INT for seq from (x, y, z) in metres or a dict of fields."""
    f = dict(frame=1, command=16, current=0, autocontinue=1, param1=0.0, param2=0.0, param3=0.0,
             param4=0.0, x=0, y=0, z=0.0, mission_type=0)
    if isinstance(item, dict):
        f.update(item)
    else:
        x, y, z = item
        f.update(x=round(x * 1e4), y=round(y * 1e4), z=z)
    return mavlink.MAVLink_mission_item_int_message(1, 1, seq, f["frame"], f["command"], f["current"],
                                                    f["autocontinue"], f["param1"], f["param2"], f["param3"],
                                                    f["param4"], f["x"], f["y"], f["z"], f["mission_type"])


def item_tuple(m) -> tuple:
    return (m.seq, m.frame, m.command, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z, m.autocontinue)
