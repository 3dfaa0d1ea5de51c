"""Seed corpora for the fuzz harnesses, recorded from real traffic (nothing is committed).

    python tools/fuzz_seeds.py [--out build/fuzz/corpus]

host:   what a SimGcs sends in an upload of 10 items, a download, a parameter session
        (PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET), arm/disarm/start/reboot
        COMMAND_LONGs, MISSION_SET_CURRENT and a clear, against the native build; each as a
        RAW and a FRAMED input (hil.fuzz_replay); and a signing session (SETUP_SIGNING, signed
        writes, a replay, unsigned and wrongly signed writes, the key's removal): RAW, and
        FRAMED (the harness signs again with the key the SETUP_SIGNING record gave).
camera: SUR_OBSTACLE frames as the OpenMV camera sends them.
imu:    JY901 0x55 packets (acceleration, rates, angles) as the IMU streams them.
ms5837: TWI scripts (tests/fuzz/fuzz_ms5837.c) of the sensor's power-on sequence with the
        datasheet's PROM and conversions (SENSORS.md's worked example), a PROM with a wrong
        CRC-4, a conversion read too early (0) and a sensor that stops answering.
"""

from __future__ import annotations

import argparse
import hashlib
import random
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hil.fuzz_replay import encode_framed, encode_raw  # noqa: E402
from hil.sensors import ms5837  # noqa: E402
from hil.backends.native import NativeSim  # noqa: E402
from hil.simgcs import SimGcs, mavlink, pool_points  # noqa: E402


class Recorder:
    """A robot whose USART0 input is recorded with the simulated time of each send."""

    def __init__(self, robot):
        self.robot = robot
        self.sends: list[tuple[float, bytes]] = []

    def feed(self, i, data):
        if i == 0:
            self.sends.append((self.robot.time_s, bytes(data)))
        self.robot.feed(i, data)

    def __getattr__(self, name):
        return getattr(self.robot, name)


def host_sessions() -> dict[str, list[tuple[float, bytes]]]:
    out = {}
    sessions = {
        "upload_download": lambda g: (g.upload(pool_points(10, seed=1)), g.download()),
        "params": _params,
        "commands": _commands,
        "clear_current": _clear_current,
        "signing": _signing,
    }
    for name, fn in sessions.items():
        with NativeSim() as sim:
            rec = Recorder(sim)
            gcs = SimGcs(rec)
            gcs.run(0.05)
            fn(gcs)
            out[name] = rec.sends
    return out


def _params(g):
    g.send(mavlink.MAVLink_param_request_list_message(1, 1))
    g.run(0.5)
    g.send(mavlink.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1))
    g.run(0.05)
    g.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 3))
    g.run(0.05)
    g.send(mavlink.MAVLink_param_set_message(1, 1, b"CRUISE_SPD", 0.2, 9))
    g.run(0.05)
    g.send(mavlink.MAVLink_param_set_message(1, 1, b"WV_X_MIN", 5.0, 9))
    g.run(0.05)


def _commands(g):
    g.upload(pool_points(3, seed=2))
    for cmd, p1 in ((400, 1), (300, 0), (193, 0), (400, 0), (246, 1)):
        g.send(mavlink.MAVLink_command_long_message(1, 1, cmd, 0, p1, 0, 0, 0, 0, 0, 0))
        g.run(0.05)


SEED_KEY = bytes(range(50, 82))
SEED_TS = 10**12  # fixed, so the seed is the same on every run


def _signing(g):
    plain = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    g.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, SEED_KEY, SEED_TS).pack(plain))
    g.sign(SEED_KEY, timestamp=SEED_TS + 1)
    g.run(0.3)
    captured = mavlink.MAVLink_param_set_message(1, 1, b"CRUISE_SPD", 0.2, 9).pack(g.tx)
    g.send_raw(captured)
    g.run(0.05)
    g.upload(pool_points(2, seed=4))
    g.send_raw(captured)  # a replay
    g.send_raw(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(plain))
    other = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    other.signing.secret_key, other.signing.sign_outgoing, other.signing.timestamp = bytes(32 * [9]), True, SEED_TS + 5
    g.send_raw(mavlink.MAVLink_param_set_message(1, 1, b"CRUISE_SPD", 0.3, 9).pack(other))
    g.run(0.05)
    g.send(mavlink.MAVLink_setup_signing_message(1, 1, bytes(32), 0))
    g.run(0.3)


def _clear_current(g):
    g.upload(pool_points(4, seed=3))
    g.send(mavlink.MAVLink_mission_set_current_message(1, 1, 2))
    g.run(0.05)
    g.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    g.run(0.05)
    g.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))
    g.run(0.05)


def camera_frames(n: int = 20, seed: int = 5) -> list[tuple[float, bytes]]:
    rng = random.Random(seed)
    tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=mavlink.MAV_COMP_ID_CAMERA)
    fields = mavlink.MAVLink_sur_obstacle_message.fieldnames
    sends = []
    for k in range(n):
        vals = []
        for f in fields:
            t = mavlink.MAVLink_sur_obstacle_message.fieldtypes[fields.index(f)]
            vals.append(rng.randrange(0, 200) if t.startswith(("uint", "int")) else rng.uniform(-3, 3))
        sends.append((k * 0.1, mavlink.MAVLink_sur_obstacle_message(*vals).pack(tx)))
    return sends


def jy901_packets(n: int = 30, seed: int = 6) -> list[tuple[float, bytes]]:
    rng = random.Random(seed)
    sends = []
    for k in range(n):
        for kind in (0x51, 0x52, 0x53):
            body = bytes([0x55, kind]) + struct.pack("<hhhh", *(rng.randrange(-32768, 32768) for _ in range(4)))
            sends.append((k * 0.01, body + bytes([sum(body) & 0xFF])))
    return sends


#: the datasheet's raw conversions (SENSORS.md's worked example, hil/parts/ms5837_slave.c),
#: and its PROM's version bits as the slave model has them
DATASHEET_D1, DATASHEET_D2 = 4958179, 6815414
SLAVE_VERSION = 0x0C


MS5837_SAMPLES = 12


def ms5837_sample(k: int, d1: int = DATASHEET_D1, d2: int = DATASHEET_D2) -> tuple[int, int]:
    """The raw D1, D2 of a script's conversion k (moving a little, so each is new)."""
    return (d1 + 37 * k if d1 else 0), d2 - 11 * k


def ms5837_scripts() -> list[bytes]:
    """TWI scripts: [ack][read bytes] per transaction, in the driver's order."""
    prom = ms5837.prom_words(version=SLAVE_VERSION)[:7]  # CRC-4 in word 0

    def session(prom_words, d1=DATASHEET_D1, d2=DATASHEET_D2, samples=MS5837_SAMPLES) -> bytearray:
        out = bytearray([0])  # reset
        for w in prom_words:
            out += bytes([0, w >> 8, w & 0xFF])
        for k in range(samples):
            a, b = ms5837_sample(k, d1, d2)
            out += bytes([0]) + bytes([0]) + a.to_bytes(3, "big")  # convert D1, read it
            out += bytes([0]) + bytes([0]) + b.to_bytes(3, "big")  # convert D2, read it
        return out

    good = session(prom)
    bad_crc = session([prom[0] ^ 0x1000] + prom[1:], samples=2)
    early = session(prom, d1=0, samples=3)
    gone = session(prom, samples=3) + bytes([1, 1, 1])
    return [bytes(good), bytes(bad_crc), bytes(early), bytes(gone)]


def corpora() -> dict[str, list[bytes]]:
    host = host_sessions()
    cam, imu = camera_frames(), jy901_packets()
    return {
        "host": [enc(s) for s in host.values() for enc in (encode_raw, encode_framed)],
        "camera": [encode_raw(cam), encode_framed(cam)],
        "imu": [encode_raw(imu)],
        "ms5837": ms5837_scripts(),
    }


def write(out: Path) -> dict[str, int]:
    counts = {}
    for name, inputs in corpora().items():
        d = out / name
        d.mkdir(parents=True, exist_ok=True)
        for data in inputs:
            (d / ("seed-" + hashlib.sha1(data).hexdigest()[:16])).write_bytes(data)
        counts[name] = len(inputs)
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fuzz" / "corpus")
    a = ap.parse_args(argv)
    for name, n in write(a.out).items():
        print(f"{name}: {n} seed inputs in {a.out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
