"""MAVLink 2 signing on the host link (issue 10, item 6): with a key installed, the messages
that change state must be signed with it and fresh; the rest flows. Native build and the
real AVR image (simulated time); pymavlink signs and checks on the ground station's side."""

from __future__ import annotations

import hashlib

import pytest

from hil.simgcs import SimGcs, mavlink, signing_now

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(101, 133))
EE_META, EE_KEY = 448, 4064  # app.h: the signing record and the key


def plain_packer(sysid=255, compid=190):
    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def signed_packer(key, ts, link_id=0):
    p = plain_packer()
    p.signing.secret_key, p.signing.sign_outgoing, p.signing.timestamp, p.signing.link_id = key, True, ts, link_id
    return p


def install(gcs: SimGcs, key: bytes = KEY) -> int:
    """Installs key with an unsigned SETUP_SIGNING (no key yet); signs from then on; waits
    for the robot's signed SUR_SIGNING saying ACTIVE. Returns the initial timestamp."""
    ts = signing_now()
    gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, key, ts).pack(plain_packer()))
    gcs.sign(key, timestamp=ts + 1)
    st = gcs.recv("SUR_SIGNING", 3.0, pred=lambda m: m.state == mavlink.SUR_SIGNING_STATE_ACTIVE)
    assert st is not None, "the key did not take"
    assert st.get_signed()
    return ts


def status(gcs: SimGcs):
    gcs.drain()
    m = gcs.recv("SUR_SIGNING", 1.5)
    assert m is not None
    return m


def param(gcs: SimGcs, name: str, packer=None) -> float:
    gcs.drain()
    msg = mavlink.MAVLink_param_request_read_message(1, 1, name.encode(), -1)
    gcs.send_raw(msg.pack(packer or plain_packer()))  # read-only: unsigned is fine
    m = gcs.recv("PARAM_VALUE", 1.0, pred=lambda m: m.param_id == name)
    assert m is not None
    return m.param_value


def test_with_a_key_unsigned_writes_change_nothing_and_signed_ones_work(robot):
    gcs = SimGcs(robot)
    install(gcs)
    plain = plain_packer()
    gcs.drain()
    gcs.send_raw(mavlink.MAVLink_mission_count_message(1, 1, 2, 0).pack(plain))
    gcs.send_raw(SimGcs.tx_param_set("WP_RADIUS", 0.2).pack(plain))
    gcs.send_raw(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(plain))  # arm
    gcs.run(0.6)
    kinds = {m.get_type() for m in gcs.inbox}
    assert not kinds & {"MISSION_REQUEST_INT", "MISSION_ACK", "COMMAND_ACK", "PARAM_VALUE"}, kinds
    assert param(gcs, "WP_RADIUS") == pytest.approx(0.10)
    hb = gcs.recv("HEARTBEAT", 1.5)
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    st = status(gcs)
    assert (st.refused_unsigned, st.refused_bad, st.refused_replay, st.accepted) == (3, 0, 0, 0)
    # read-only traffic without a signature still gets its answers
    gcs.drain()
    gcs.send_raw(mavlink.MAVLink_mission_request_list_message(1, 1, 0).pack(plain))
    assert gcs.recv("MISSION_COUNT", 1.0).count == 0
    assert gcs.recv("ATTITUDE", 1.0).get_signed()  # telemetry flows, signed
    # the same writes, signed
    assert gcs.upload([(0.5, 0.5, 0.2), (1.0, 0.5, 0.2)]) == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.2))
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.2)
    gcs.send(mavlink.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    ack = gcs.recv("COMMAND_ACK", 1.0)
    assert (ack.command, ack.result) == (400, mavlink.MAV_RESULT_ACCEPTED)
    st = status(gcs)
    assert (st.refused_unsigned, st.accepted) == (3, 5)  # MISSION_COUNT, 2 items, PARAM_SET, arm


def test_replayed_signed_packet_is_refused_also_after_a_reboot_and_the_key_survives(robot):
    gcs = SimGcs(robot)
    install(gcs)
    captured = SimGcs.tx_param_set("WP_RADIUS", 0.2).pack(gcs.tx)
    gcs.send_raw(captured)
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.2)
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.3))
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.3)
    gcs.send_raw(captured)
    gcs.run(0.3)
    assert param(gcs, "WP_RADIUS") == pytest.approx(0.3)
    assert status(gcs).refused_replay == 1
    gcs.run(1.2)  # the parameter record lands (8 + 4 x 54 bytes at 3.4 ms each)
    gcs.drain()
    robot.reset()
    st = gcs.recv("SUR_SIGNING", 3.0)  # signed with the stored key: it survived the reboot
    assert st is not None and st.state == mavlink.SUR_SIGNING_STATE_ACTIVE and st.refused_replay == 0
    gcs.send_raw(captured)
    gcs.run(0.3)
    assert param(gcs, "WP_RADIUS") == pytest.approx(0.3)
    assert status(gcs).refused_replay == 1
    # our timestamp followed the robot's signed frames (as pymavlink does): fresh writes work
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.25))
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.25)


def test_wrong_key_is_refused_and_counted(robot):
    gcs = SimGcs(robot)
    install(gcs)
    evil = signed_packer(OTHER_KEY, signing_now() + 10**6)
    gcs.send_raw(SimGcs.tx_param_set("WP_RADIUS", 0.2).pack(evil))
    gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, OTHER_KEY, signing_now()).pack(evil))
    gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, OTHER_KEY, signing_now()).pack(plain_packer()))
    gcs.run(0.5)
    assert param(gcs, "WP_RADIUS") == pytest.approx(0.10)
    st = status(gcs)
    assert (st.refused_bad, st.refused_unsigned, st.state) == (2, 1, mavlink.SUR_SIGNING_STATE_ACTIVE)
    assert st.get_signed()  # still signed with our key: SETUP_SIGNING changed nothing


@pytest.mark.native
def test_new_key_by_signed_setup_and_removal_by_zero_key(native_robot):
    robot = native_robot
    gcs = SimGcs(robot)
    install(gcs)
    ts = signing_now() + 100
    gcs.send(mavlink.MAVLink_setup_signing_message(1, 1, OTHER_KEY, ts))
    gcs.sign(OTHER_KEY, timestamp=ts + 1)
    st = gcs.recv("SUR_SIGNING", 3.0, pred=lambda m: m.state == 1)
    assert st is not None  # verified with the new key
    assert robot.eeprom_read(EE_KEY, 32) == OTHER_KEY
    gcs.send(mavlink.MAVLink_setup_signing_message(1, 1, bytes(32), 0))
    gcs.sign(None)
    gcs.run(0.5)
    st = status(gcs)
    assert st.state == mavlink.SUR_SIGNING_STATE_NONE and not st.get_signed()
    assert robot.eeprom_read(EE_META, 3) == b"\xff\xff\xff"
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.2))  # unsigned is obeyed again
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.2)


def test_the_jumper_removes_the_key_at_boot(robot):
    gcs = SimGcs(robot)
    install(gcs)
    gcs.run(0.3)
    robot.key_jumper(True)
    robot.reset()
    gcs.sign(None)
    st = gcs.recv("SUR_SIGNING", 3.0)
    assert st.state == mavlink.SUR_SIGNING_STATE_NONE and st.flags & mavlink.SUR_SIGNING_FLAGS_JUMPER
    assert not st.get_signed()
    gcs.run(0.2)
    assert robot.eeprom_read(EE_META, 3) == b"\xff\xff\xff"
    robot.key_jumper(False)
    robot.reset()
    st = gcs.recv("SUR_SIGNING", 3.0)
    assert (st.state, st.flags) == (mavlink.SUR_SIGNING_STATE_NONE, 0)
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.2))
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.2)


@pytest.mark.native
def test_mavproxy_passphrase_key(native_robot):
    """MAVProxy's `signing setup PASSPHRASE` uses sha256(passphrase) as the key."""
    gcs = SimGcs(native_robot)
    key = hashlib.sha256(b"pool night shift").digest()
    install(gcs, key)
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.2))
    assert gcs.recv("PARAM_VALUE", 1.0).param_value == pytest.approx(0.2)
    assert status(gcs).accepted == 1


@pytest.mark.native
def test_torn_install_locks_until_the_jumper(native_robot):
    """A power cut in the middle of an install leaves the record damaged: nothing that changes
    state is obeyed (fail closed) until the jumper removes it."""
    robot = native_robot
    gcs = SimGcs(robot)
    gcs.run(0.5)
    robot.eeprom_cut(10, "erased")  # the 11th byte of the install: inside the key
    gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, KEY, signing_now()).pack(plain_packer()))
    gcs.run(0.5)
    st = gcs.recv("SUR_SIGNING", 3.0)
    assert st.state == mavlink.SUR_SIGNING_STATE_LOCKED
    gcs.send(SimGcs.tx_param_set("WP_RADIUS", 0.2))
    gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, KEY, signing_now()).pack(plain_packer()))
    gcs.run(0.5)
    assert param(gcs, "WP_RADIUS") == pytest.approx(0.10)
    assert status(gcs).refused_unsigned == 2  # the PARAM_SET and the new SETUP_SIGNING
    robot.key_jumper(True)
    robot.reset()
    gcs.run(0.3)
    assert status(gcs).state == mavlink.SUR_SIGNING_STATE_NONE


@pytest.mark.avr
def test_signed_upload_and_download_of_40_items_on_the_avr_image(avr_robot):
    """Every item verified and every request and item signed (two SHA-256 blocks each way):
    the 40 items come back identical, no watchdog reset, the stack keeps its margin."""
    from hil.simgcs import expect_items, pool_points
    robot = avr_robot
    gcs = SimGcs(robot)
    install(gcs)
    items = pool_points(40, seed=11)
    t0 = robot.time_s
    assert gcs.upload(items) == mavlink.MAV_MISSION_ACCEPTED
    upload_s = robot.time_s - t0
    assert gcs.download() == expect_items(items)
    st = status(gcs)
    assert (st.accepted, st.refused_unsigned, st.refused_bad, st.refused_replay) == (41 + 1, 0, 0, 0)  # + the ACK
    sur_status = gcs.recv("SUR_STATUS", 1.5)
    assert robot.resets == 0 and sur_status.stack_free > 3000
    assert upload_s < 40 * 0.06  # EEPROM-bound (14 bytes x 3.4 ms = 48 ms an item), not CPU-bound
