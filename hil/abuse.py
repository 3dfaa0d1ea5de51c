"""The robot under abuse: floods of random bytes on its UARTs, oversize and truncated
frames, and the checks that it still serves a ground station afterwards. Used by
tests/test_avr_abuse.py (short) and bench/abuse.py (1 MB per UART).

Works on either backend (hil.backends.avr.AvrSim, hil.backends.native.NativeSim): bytes go in through
feed(), the robot's output is taken and parsed as it comes.
"""

from __future__ import annotations

import random
from collections import Counter
from dataclasses import dataclass, field

from hil.simgcs import SimGcs, expect_items, mavlink, pool_points

PARAM_COUNT = 54  # firmware/atmega2560/core/params.h
STACK_PAINT = 0xC5  # the robot image paints its free RAM with this at boot


@dataclass
class FloodResult:
    fed: dict[int, int]                 #: bytes fed per UART
    sim_s: float                        #: simulated seconds the flood took
    host_out: Counter = field(default_factory=Counter)  #: message types the robot sent meanwhile
    heartbeats_t: list[float] = field(default_factory=list)  #: when each HEARTBEAT arrived (sim s)
    statuses: list = field(default_factory=list)  #: the SUR_STATUS messages meanwhile

    @property
    def max_cpu_load_permille(self) -> int:
        return max((st.cpu_load for st in self.statuses), default=0)


def flood(robot, sizes: dict[int, int], seed: int = 0, chunk: int = 2048, step_s: float = 0.02,
          backlog: int = 4096, min_s: float = 0.0) -> FloodResult:
    """Random bytes into each UART in `sizes` (bytes), fed in chunks while the robot runs,
    keeping up to `backlog` bytes queued per UART so each line stays busy at its full
    rate; runs until every byte entered its UART (and at least `min_s`)."""
    rng = random.Random(seed)
    left = dict(sizes)
    fed = {u: 0 for u in sizes}
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    res = FloodResult(fed=fed, sim_s=0.0)
    t0 = robot.time_s
    while True:
        for u, n in left.items():
            if n and robot.rx_pending(u) < backlog:
                k = min(chunk, n)
                robot.feed(u, rng.randbytes(k))
                left[u] -= k
                fed[u] += k
        robot.run_seconds(step_s)
        for m in parser.parse_buffer(robot.take(0)) or []:
            t = m.get_type()
            if t != "BAD_DATA":
                res.host_out[t] += 1
                if t == "HEARTBEAT":
                    res.heartbeats_t.append(robot.time_s - t0)
                elif t == "SUR_STATUS":
                    res.statuses.append(m)
        for u in range(1, robot.UARTS):
            robot.take(u)
        if not any(left.values()) and all(robot.rx_pending(u) == 0 for u in sizes) \
                and robot.time_s - t0 >= min_s:
            break
    res.sim_s = robot.time_s - t0
    return res


def param_list(gcs: SimGcs, timeout_s: float = 3.0) -> dict[int, tuple[str, float, int]]:
    """PARAM_REQUEST_LIST, and every PARAM_VALUE that comes back: index -> (id, value, count)."""
    gcs.drain()
    gcs.send(mavlink.MAVLink_param_request_list_message(1, 1))
    got: dict[int, tuple[str, float, int]] = {}
    while True:
        m = gcs.recv("PARAM_VALUE", timeout_s=0.5)
        if m is None:
            return got
        got[m.param_index] = (m.param_id, m.param_value, m.param_count)


def request(gcs: SimGcs, msg, answer: str, tries: int, timeout_s: float = 0.1):
    """Sends msg until `answer` comes (up to `tries` times); (answer, tries used)."""
    for k in range(1, tries + 1):
        gcs.drain()
        gcs.send(msg)
        m = gcs.recv(answer, timeout_s=timeout_s)
        if m is not None:
            return m, k
    return None, tries


def serves(robot, seed: int = 7) -> dict:
    """What a clean ground station gets now: a HEARTBEAT, every parameter, an upload and a
    download of 10 items (the mission is replaced: read the old one first)."""
    gcs = SimGcs(robot)
    gcs.drain()
    hb = gcs.recv("HEARTBEAT", timeout_s=1.5)
    params = param_list(gcs)
    items = pool_points(10, seed=seed)
    ack = gcs.upload(items)
    back = gcs.download()
    return {"heartbeat": hb is not None and hb.type == mavlink.MAV_TYPE_SUBMARINE,
            "params": params, "upload_ack": ack, "download_ok": back == expect_items(items)}


def garbage_frames(rng: random.Random, n: int) -> list[bytes]:
    """MAVLink 2 look-alikes that must not hurt: payload length 255 (over the firmware's
    64-byte cap) with garbage, and frames cut short at a random point."""
    out = []
    for k in range(n):
        if k % 2 == 0:
            out.append(bytes([0xFD, 255, 0, 0, rng.randrange(256), 255, 190]) + rng.randbytes(3 + 255 + 2))
        else:
            full = bytes([0xFD, rng.randrange(1, 65), 0, 0, 0, 255, 190]) + rng.randbytes(80)
            out.append(full[:rng.randrange(1, 12 + full[1])])
    return out


def stack_free(sim) -> int:
    """Bytes between the deepest stack use so far and the end of .bss (AVR image only)."""
    lo, hi = sim._stack_region()
    return (hi - lo + 1) - sim.stack_high_water(STACK_PAINT)
