"""MAVLink 2 signing keys for the robot's host link (mavlink.io, "Message Signing").

    key = new_key()                        # 32 random bytes
    write_key_file("robot.key", key)       # 64 hex digits + newline, mode 0600, all or nothing
    key = read_key_file("robot.key")       # the 32 bytes again
    install(link, key)                     # SETUP_SIGNING, then a signed round trip proves it

A key file holds either 64 hex digits (the 32-byte key, what ``sur key new`` writes) or a
passphrase: any other text, whose SHA-256 is the key, as MAVProxy's ``signing setup
PASSPHRASE`` makes it (one line; surrounding whitespace and the newline are not part of it).
So a robot set up by MAVProxy is commanded by ``sur --key FILE`` with the passphrase in FILE,
and one set up by ``sur key install`` is reached from MAVProxy with ``signing key`` ... of the
same passphrase, or with the hex key file.
"""

from __future__ import annotations

import hashlib
import os
import re
import time

from . import fileio
from .errors import KeyFileError, LinkTimeout, SigningError

KEY_BYTES = 32
EPOCH_2015 = 1420070400  # MAVLink signing timestamps count 10 us units from 2015-01-01 UTC
_HEX_KEY = re.compile(r"[0-9a-fA-F]{64}")


def new_key() -> bytes:
    """A fresh random key (the OS's CSPRNG)."""
    return os.urandom(KEY_BYTES)


def key_from_text(text: str) -> bytes:
    """The key a key file's text stands for: 64 hex digits as they are, else the SHA-256 of the
    passphrase (MAVProxy's ``signing setup``). KeyFileError for empty text."""
    t = text.strip()
    if not t:
        raise KeyFileError("empty key (a key file holds 64 hex digits or a passphrase)")
    if _HEX_KEY.fullmatch(t):
        return bytes.fromhex(t)
    return hashlib.sha256(t.encode("utf-8")).digest()


def read_key_file(path) -> bytes:
    """The 32-byte key in ``path`` (see the module docstring); KeyFileError naming the file."""
    try:
        with open(path, "rb") as f:
            raw = f.read(4096)
    except FileNotFoundError:
        raise KeyFileError(f"{path}: no such key file (make one with `sur key new {path}`)") from None
    except OSError as e:
        raise KeyFileError(f"{path}: cannot read the key file: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise KeyFileError(f"{path}: not a key file (not text: 64 hex digits or a passphrase)") from None
    if "\n" in text.strip():
        raise KeyFileError(f"{path}: a key file holds one line (64 hex digits or a passphrase)")
    try:
        return key_from_text(text)
    except KeyFileError as e:
        raise KeyFileError(f"{path}: {e}") from None


def write_key_file(path, key: bytes, force: bool = False) -> None:
    """Writes ``key`` as 64 hex digits, mode 0600, all or nothing; refuses to replace an
    existing file unless ``force`` (a lost key locks you out until the jumper)."""
    if len(key) != KEY_BYTES:
        raise ValueError(f"a key is {KEY_BYTES} bytes, got {len(key)}")
    if os.path.exists(path) and not force:
        raise KeyFileError(f"{path}: exists; not overwritten (the robot may hold that key): use --force")
    try:
        fileio.write_atomic(path, (key.hex() + "\n").encode(), mode=0o600)
    except OSError as e:
        raise KeyFileError(f"{path}: cannot write: {e.strerror or e}") from None


def timestamp_now() -> int:
    """A signing timestamp for now: 10 us units since 2015-01-01 UTC (as mavutil)."""
    return int((max(time.time(), EPOCH_2015) - EPOCH_2015) * 100_000)


def install(link, key: bytes, *, old_key: bytes | None = None, timeout_s: float = 3.0, retries: int = 2,
            heartbeat_timeout_s: float = 3.0) -> int:
    """Installs ``key`` on the robot with SETUP_SIGNING (signed with ``old_key`` when the robot
    already has one), then proves it took: the robot's SUR_SIGNING verified with the new key
    says ACTIVE (the robot uses a key only once it is in EEPROM), and a signed COMMAND_LONG
    (MAV_CMD_REQUEST_MESSAGE, HEARTBEAT) is accepted. Returns the initial timestamp.
    SigningError when the robot does not take it after ``retries`` resends."""
    mav = link.dialect
    if old_key is not None:
        link.setup_signing(old_key)
    if link.target_system is None:
        link.wait_heartbeat(heartbeat_timeout_s)
    for _ in range(retries + 1):
        ts = max(timestamp_now(), link.mav.signing.timestamp or 0)
        if old_key is not None:
            link.setup_signing(old_key, timestamp=ts)
        else:
            link.disable_signing()
        link.send(mav.MAVLink_setup_signing_message(link.target_system, link.target_component, key, ts))
        link.setup_signing(key, timestamp=ts + 1)
        st = link.recv("SUR_SIGNING", timeout_s, pred=lambda m: m.get_signed()
                       and m.state == mav.SUR_SIGNING_STATE_ACTIVE)
        if st is None:
            continue
        from . import command
        try:
            res = command.command(link, "MAV_CMD_REQUEST_MESSAGE", mav.MAVLINK_MSG_ID_HEARTBEAT,
                                  timeout_s=timeout_s, retries=retries)
        except LinkTimeout:
            continue
        if res.accepted:
            return ts
    hint = ("the robot already has a key: give it with --old-key FILE, or remove it with the jumper"
            if link.robot_signs_without_our_key() else "is it on this port?")
    raise SigningError(f"{link.name}: the robot did not take the key ({hint})")


def remove(link, *, timeout_s: float = 3.0, retries: int = 2, heartbeat_timeout_s: float = 3.0) -> None:
    """Removes the robot's key with a SETUP_SIGNING of zeros, signed with the key the link
    signs with (Link.setup_signing); proven by an unsigned SUR_SIGNING saying NONE."""
    mav = link.dialect
    if link.target_system is None:
        link.wait_heartbeat(heartbeat_timeout_s)
    for _ in range(retries + 1):
        link.send(mav.MAVLink_setup_signing_message(link.target_system, link.target_component, bytes(KEY_BYTES), 0))
        st = link.recv("SUR_SIGNING", timeout_s, pred=lambda m: m.state == mav.SUR_SIGNING_STATE_NONE)
        if st is not None:
            link.disable_signing()
            return
    raise SigningError(f"{link.name}: the robot kept its key (is --key the key it holds?)")
