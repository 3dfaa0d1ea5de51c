"""The camera's MAVLink 2 code (firmware/openmv/surlink.py, pose.py, tracker.py) under
CPython against pymavlink with the project dialect."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from hil.camera.runner import SCRIPT_DIR
from hil.camera.scene import Obstacle, Scene
from hil.openmv.board import Board
from sur import dialect


@pytest.fixture(scope="module")
def fw():
    b = Board(lambda t: None)
    names = ("config", "surlink", "pose", "tracker", "camgeom", "pipeline")
    return {n: b.load_module(SCRIPT_DIR, n) for n in names}


@pytest.fixture(scope="module")
def mav():
    return dialect.load()


def pym(mav, sysid=1, compid=100):
    m = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    m.robust_parsing = True
    return m


def test_crc16_mcrf4xx_check_value(fw):
    assert fw["surlink"].crc16(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check


def test_heartbeat_and_obstacle_bytes_equal_pymavlink_with_sequence_numbers(fw, mav):
    sl = fw["surlink"]
    ours = sl.Packer(1, 100)
    theirs = pym(mav)
    for i in range(300):  # sequence wraps at 256
        if i % 7 == 0:
            a = ours.heartbeat()
            b = theirs.heartbeat_encode(mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                        mav.MAV_STATE_ACTIVE).pack(theirs)
        else:
            vals = [random.Random(i).uniform(-3, 3) for _ in range(11)]
            flags = i % 4
            tid = i % 5  # 0 and flags 0: payload with trailing zeros, truncated by both
            a = ours.obstacle(1000 * i, *vals, tid, flags)
            b = theirs.sur_obstacle_encode(1000 * i, *vals, tid, flags).pack(theirs)
        theirs.seq = (theirs.seq + 1) % 256  # what MAVLink.send() does after pack()
        assert a == b, f"packet {i}"
    assert ours.seq == 300 % 256
    # decoded back by pymavlink
    rx = pym(mav)
    got = rx.parse_buffer(ours.obstacle(42, 1.0, -0.5, 0.25, 0.1, 0, 0, 0.125, 0.125, 0.01, 0.02, 0.005, 3, 1))
    (m,) = got
    assert m.get_type() == "SUR_OBSTACLE" and m.get_srcSystem() == 1 and m.get_srcComponent() == 100
    assert (m.time_boot_ms, m.id, m.flags) == (42, 3, 1)
    assert m.y == pytest.approx(-0.5) and m.radius == pytest.approx(0.125)


def test_every_packet_of_a_rendered_run_decodes_and_equals_pymavlinks_packing(mav):
    sc = Scene(robot_start_m=(0, 0, 0.2), obstacles=(
        Obstacle("sphere", (1.5, -0.3, 0.2), 0.125, velocity_mps=(0, 0.1, 0), color_rgb=(220, 40, 40)),
        Obstacle("cylinder", (2.0, 0.5, 0.5), 0.10, color_rgb=(40, 200, 60))))
    from hil.camera.runner import CameraRunner
    cam = CameraRunner(SCRIPT_DIR, sc, seed=1)
    raw = b""
    try:
        for k in range(1, 81):
            cam.advance(k * 0.05, sc.robot_pose(), sc.obstacle_states(k * 0.05))
            raw += cam.to_autopilot()
    finally:
        cam.close()
    rx = pym(mav)
    msgs = rx.parse_buffer(raw)
    assert rx.total_receive_errors == 0
    kinds = [m.get_type() for m in msgs]
    # the loop starts after the 2 s settle, first frame 2.05 s: heartbeats at 2.05 and 3.05 s
    assert kinds.count("HEARTBEAT") == 2 and kinds.count("SUR_OBSTACLE") >= 60
    assert len(raw) == sum(len(m.get_msgbuf()) for m in msgs), "no byte outside a frame"
    seqs = [m.get_seq() for m in msgs]
    assert seqs == [i % 256 for i in range(len(msgs))]
    for m in msgs:  # re-packed by pymavlink with the same header: the same bytes
        tx = pym(mav)
        tx.seq = m.get_seq()
        fields = [getattr(m, f) for f in m.fieldnames]
        again = type(m)(*fields).pack(tx)
        assert again == bytes(m.get_msgbuf())
    hb = [m for m in msgs if m.get_type() == "HEARTBEAT"][0]
    assert hb.type == mav.MAV_TYPE_CAMERA and hb.get_srcComponent() == mav.MAV_COMP_ID_CAMERA


def test_parser_takes_attitude_and_local_position_through_garbage_and_bad_crcs(fw, mav):
    sl = fw["surlink"]
    ap = pym(mav, 1, 1)
    rnd = random.Random(3)
    want, stream = [], b""
    for i in range(40):
        if i % 2:
            f = (i * 100, 0.01 * i, -0.02 * i, 1.5 - 0.1 * i, 0.001, 0.002, 0.003)
            pkt = ap.attitude_encode(*f).pack(ap)
            want.append((30, f))
        else:
            f = (i * 100, 0.1 * i, 0.2, 0.3, 0.0, 0.0, 0.0)  # zero velocities: truncated payload
            pkt = ap.local_position_ned_encode(*f).pack(ap)
            want.append((32, f))
        junk = bytes(rnd.randrange(256) for _ in range(rnd.randrange(0, 20)))
        if i % 5 == 0:
            junk += b"\xfd\x1c\x00\x00\x07\x01\x01\x1e\x00\x00" + bytes(30)  # bad CRC
        if i % 9 == 0:  # a heartbeat from the autopilot and a message the camera ignores
            junk += ap.heartbeat_encode(12, 8, 0, 0, 4).pack(ap)
            junk += ap.system_time_encode(1, 2).pack(ap)
        stream += junk + pkt
    p = sl.Parser()
    got = []
    pos = 0
    while pos < len(stream):  # arbitrary chunking, as UART reads come
        n = rnd.randrange(1, 64)
        got += p.feed(stream[pos:pos + n])
        pos += n
    got = [(mid, f) for mid, sysid, compid, f in got if mid in (30, 32)]
    assert [g[0] for g in got] == [w[0] for w in want]
    for (mid, f), (_, w) in zip(got, want):
        assert f[0] == w[0]
        assert np.allclose(f[1:], w[1:], rtol=1e-6, atol=1e-7)
    assert p.errors > 0


def test_clock_offset_filter_keeps_the_least_delayed_sample(fw):
    P = fw["pose"].Pose(300, 200)
    true_offset = 12345
    rnd = random.Random(1)
    for k in range(50):
        cam_ms = 1000 + 100 * k
        latency = rnd.uniform(0, 50)  # up to a frame late
        P.on_attitude((int(cam_ms + true_offset - latency), 0, 0, 0, 0, 0, 0), cam_ms)
    assert true_offset - 5 <= P.offset_ms <= true_offset
    assert P.autopilot_ms(0) == P.offset_ms


def test_clock_offset_needs_the_autopilots_phase_walk(fw):
    """The camera reads its UART once a frame (every 50 ms) and keeps the least delayed
    sample. A 10 Hz pose stream locked in phase just after the reads waits a whole frame every
    time: the offset comes out 50 ms low, every frame stamped that early (the emulation did
    so). The autopilot walks the stream's phase (telem.c: one 20 ms tick longer for four
    frames, one shorter for four): some message then comes in just before a read, and the
    offset is right within the walk's step."""
    true_offset = 12345
    for walk, lo, hi in ((False, -50.5, -49.5), (True, -10.5, 0.0)):
        P = fw["pose"].Pose(300, 200)
        t_send, k = 1000, 0
        while t_send < 7000:
            arrive = t_send + 1                             # the line time
            read = (arrive // 50 + 1) * 50                  # the next frame's read
            P.on_attitude((int(t_send + true_offset), 0, 0, 0, 0, 0, 0), read)
            step = 5 + ((1 if (k & 4) == 0 else -1) if walk else 0)  # ticks of 20 ms
            t_send += 20 * step
            k += 1
        assert lo <= P.offset_ms - true_offset <= hi, (walk, P.offset_ms - true_offset)


def test_pose_interpolation_and_extrapolation(fw):
    P = fw["pose"].Pose(300, 200)
    P.on_local_position((1000, 0.0, 0.0, 0.2, 0.1, 0.0, 0.0))
    P.on_local_position((1100, 0.01, 0.0, 0.2, 0.1, 0.0, 0.0))
    P.on_attitude((1000, 0.0, 0.0, 3.1, 0.0, 0.0, 0.0), 0)
    P.on_attitude((1100, 0.0, 0.0, -3.1, 0.0, 0.0, 0.0), 100)  # yaw wraps through pi
    p, R = P.at(1050)
    assert p[0] == pytest.approx(0.005)
    yaw = math.atan2(R[1][0], R[0][0])
    assert abs(abs(yaw) - math.pi) < 1e-9
    p, _ = P.at(1200)  # 100 ms past: extrapolated with the velocity
    assert p[0] == pytest.approx(0.02)
    p, _ = P.at(5000)  # held after 300 ms
    assert p[0] == pytest.approx(0.01 + 0.1 * 0.3)
    none = fw["pose"].Pose(300, 200)
    assert none.at(1000) == ((0.0, 0.0, 0.0), fw["pose"].rot_zyx(0, 0, 0))
    assert none.autopilot_ms(777) == 777


def test_tracker_gating_keeps_two_close_tracks_apart_and_confirms_after_three_hits(fw):
    cfg = fw["config"]
    T = fw["tracker"].Tracker(cfg)
    var = (0.01 ** 2,) * 3
    for k in range(20):
        t = 1000 + 50 * k
        a = (1.0, -0.15 + 0.005 * k, 0.2)   # two spheres 30 cm apart, crossing slowly
        b = (1.0, 0.15 - 0.005 * k, 0.2)
        meas = [(0, a, var, 0.125), (0, b, var, 0.125)] if k % 2 else [(0, b, var, 0.125), (0, a, var, 0.125)]
        live, lost = T.step(t, meas)
        if k < cfg.CONFIRM_HITS - 1:
            assert live == []
    assert len(live) == 2 and lost == []
    by_y = sorted(live, key=lambda tr: tr.p[1])
    assert by_y[0].v[1] == pytest.approx(0.1, abs=0.01) and by_y[1].v[1] == pytest.approx(-0.1, abs=0.01)
    assert len({tr.id for tr in live}) == 2
    # another class at the same place is another track
    live, _ = T.step(2000, [(1, (1.0, 0.0, 0.2), var, 0.5)])
    assert len(T.tracks) == 3


def test_camera_pipeline_reports_position_in_body_axes_of_the_robot_at_the_frame(fw, mav):
    """An obstacle placed in W by the pipeline from a yawed robot comes back in B."""
    pl = fw["pipeline"]
    cfg = fw["config"]
    cam = pl.Camera(cfg)
    ap = pym(mav, 1, 1)
    yaw = math.radians(30)
    for k in range(3):
        cam.feed(ap.attitude_encode(100 * k, 0, 0, yaw, 0, 0, 0).pack(ap), 100 * k)
        cam.feed(ap.local_position_ned_encode(100 * k, 1.0, 2.0, 0.3, 0, 0, 0).pack(ap), 100 * k)

    class B:  # a blob of a red sphere straight ahead at ~1.2 m from the lens
        def __init__(s):
            f = cam.geom.f
            s.r = f * math.asin(0.125 / 1.2)
        def x(s): return int(160 - s.r)
        def y(s): return int(120 - s.r)
        def w(s): return int(2 * s.r)
        def h(s): return int(2 * s.r)
        def pixels(s): return int(round(math.pi * s.r * s.r))
        def cxf(s): return 159.5
        def cyf(s): return 119.5
        def code(s): return 1

    out = b""
    for k in range(5):
        out += cam.step([B()], 300 + 50 * k)
    msgs = [m for m in pym(mav).parse_buffer(out) if m.get_type() == "SUR_OBSTACLE"]
    assert msgs, "confirmed after three frames"
    m = msgs[-1]
    assert m.x == pytest.approx(0.2 + 1.2, abs=0.02) and abs(m.y) < 1e-3 and abs(m.z) < 1e-3
    assert m.time_boot_ms == 500  # autopilot clock: camera 500 ms + offset 0
