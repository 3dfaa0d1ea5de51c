"""`sur key` and `--key`: signing key files (sur.keys) and the CLI against the native robot
through a pty, as a person at the pool uses them."""

from __future__ import annotations

import hashlib
import os
import stat

import pytest

from sur import keys
from sur.cli import main
from sur.errors import KeyFileError


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_key_new_writes_64_hex_digits_mode_0600_and_refuses_to_overwrite(capsys, tmp_path):
    f = tmp_path / "robot.key"
    code, out, _ = run(capsys, "key", "new", f)
    assert code == 0 and "robot.key" in out
    text = f.read_text()
    assert len(text) == 65 and text.endswith("\n") and len(bytes.fromhex(text.strip())) == 32
    assert stat.S_IMODE(os.stat(f).st_mode) == 0o600
    code, _, err = run(capsys, "key", "new", f)
    assert code == 8 and "exists" in err and "--force" in err
    assert f.read_text() == text  # untouched
    code, _, _ = run(capsys, "key", "new", f, "--force")
    assert code == 0 and f.read_text() != text and stat.S_IMODE(os.stat(f).st_mode) == 0o600
    assert [p.name for p in tmp_path.iterdir()] == ["robot.key"]  # no temporary file left


def test_key_file_is_hex_or_a_mavproxy_passphrase(tmp_path):
    hexkey = bytes(range(32))
    (tmp_path / "a").write_text(hexkey.hex().upper() + "\n")
    assert keys.read_key_file(tmp_path / "a") == hexkey
    (tmp_path / "b").write_text("  pool night shift \n")
    assert keys.read_key_file(tmp_path / "b") == hashlib.sha256(b"pool night shift").digest()
    for name, text, why in (("c", "\n", "empty"), ("d", "one\ntwo\n", "one line")):
        (tmp_path / name).write_text(text)
        with pytest.raises(KeyFileError, match=why):
            keys.read_key_file(tmp_path / name)
    (tmp_path / "e").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(KeyFileError, match="not text"):
        keys.read_key_file(tmp_path / "e")


def test_missing_key_file_exits_8_before_touching_the_port(capsys, tmp_path):
    code, _, err = run(capsys, "arm", "--port", tmp_path / "no-such-port", "--key", tmp_path / "nokey")
    assert code == 8 and "no such key file" in err and "sur key new" in err


@pytest.mark.native
def test_install_passphrase_key_then_only_signed_commands_are_obeyed(capsys, tmp_path, native_robot):
    robot = native_robot
    port = robot.open_pty(0)
    robot.start(pace=1.0)
    try:
        kf = tmp_path / "mavproxy.key"
        kf.write_text("pool night shift\n")  # MAVProxy: signing setup pool night shift
        code, out, err = run(capsys, "key", "install", "--port", port, "--key", kf)
        assert code == 0, err
        assert "a signed command was accepted" in out
        code, out, err = run(capsys, "arm", "--port", port, "--key", kf)
        assert code == 0 and "MAV_RESULT_ACCEPTED" in out, err
        code, _, err = run(capsys, "disarm", "--port", port, "--timeout", "0.3", "--retries", "0")
        assert code == 5 and "its signing key is set; try --key" in err
        other = tmp_path / "other.key"
        keys.write_key_file(other, bytes(32 * [7]))
        code, _, err = run(capsys, "disarm", "--port", port, "--key", other, "--heartbeat-timeout", "1.5")
        assert code == 5 and "signed with another key" in err
        code, out, err = run(capsys, "key", "remove", "--port", port, "--key", kf)
        assert code == 0, err
        code, out, err = run(capsys, "disarm", "--port", port)
        assert code == 0 and "MAV_RESULT_ACCEPTED" in out, err
    finally:
        robot.stop()


def _lease_record(value: int) -> bytes:
    from pymavlink.mavutil import x25crc
    b = value.to_bytes(4, "little")
    return b + bytes([x25crc(b).crc & 0xFF])


@pytest.mark.native
def test_after_a_long_power_off_sur_brings_the_robot_its_timestamp(capsys, tmp_path, native_robot):
    """Powered off a day: the robot's timestamp starts from its stored lease, a day behind
    the wall clock, and pymavlink refuses a new stream a minute behind. `sur --key` then sends
    a signed read-only request; the robot renews its lease (EEPROM) and follows, and the
    signed command is accepted."""
    from hil.simgcs import SimGcs, mavlink
    robot = native_robot
    kf = tmp_path / "robot.key"
    key = bytes(range(1, 33))
    keys.write_key_file(kf, key)
    gcs = SimGcs(robot)
    day_ago = keys.timestamp_now() - 86400 * 100_000
    gcs.send_raw(mavlink.MAVLink_setup_signing_message(1, 1, key, day_ago).pack(
        mavlink.MAVLink(None, srcSystem=255, srcComponent=190)))
    gcs.run(1.0)
    old_lease = (day_ago >> 16) + 512
    assert robot.eeprom_read(448 + 3, 10) == _lease_record(old_lease) * 2  # as installed
    robot.reset()  # as if it had been off since
    port = robot.open_pty(0)
    robot.start(pace=1.0)
    try:
        code, out, err = run(capsys, "arm", "--port", port, "--key", kf)
        assert code == 0 and "MAV_RESULT_ACCEPTED" in out, err
    finally:
        robot.stop()
    rec = robot.eeprom_read(448 + 3, 10)
    leases = [int.from_bytes(rec[i:i + 4], "little") for i in (0, 5)]
    # renewed twice: at boot (our timestamp starts at the lease) and for the host's timestamp
    assert min(leases) == old_lease + 512 and max(leases) >= (keys.timestamp_now() >> 16) + 500


def test_monitor_shows_the_signing_state_and_refusals():
    from sur import dialect
    from sur.monitor import MonitorState
    mav = dialect.load()
    st = MonitorState(mav)
    tx = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    m = mav.MAVLink_sur_signing_message(123, 5, 3, 2, 1, 0, mav.SUR_SIGNING_STATE_ACTIVE, 0, 1)
    st.feed(tx.decode(bytearray(m.pack(tx))), 1.0)
    assert "signing    ACTIVE, accepted 5, refused unsigned 3 bad 2 replay 1 other 0" in st.render(1.5).splitlines()
    assert "signing ACTIVE, accepted 5" in st.line(1.5)
