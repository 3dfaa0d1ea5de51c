# MAVLink 2 on the camera link: pack HEARTBEAT and SUR_OBSTACLE, parse ATTITUDE and
# LOCAL_POSITION_NED. Plain MicroPython (runs under CPython too).
#
# Framing (MAVLink 2, unsigned): 0xFD len incompat compat seq sysid compid msgid(3 LE)
# payload crc(2 LE). The CRC is CRC-16/MCRF4XX (X.25) over everything after 0xFD, then the
# message's CRC_EXTRA byte. As pymavlink does, trailing zero bytes of a payload are dropped
# (at least one byte stays) and a receiver zero-extends a short payload.
import struct

STX = 0xFD
MSG_HEARTBEAT = 0
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_SUR_OBSTACLE = 43000

# msgid -> (CRC_EXTRA, full payload length); from common.xml and firmware/protocol/sur.xml
CRC_EXTRA = {
    MSG_HEARTBEAT: (50, 9),
    MSG_ATTITUDE: (39, 28),
    MSG_LOCAL_POSITION_NED: (185, 28),
    MSG_SUR_OBSTACLE: (106, 50),
}

MAV_TYPE_CAMERA = 30
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4

FLAG_DYNAMIC = 1
FLAG_LOST = 2


def crc16(data, crc=0xFFFF):
    for b in data:
        tmp = (b ^ crc) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


class Packer:
    """Frames messages from one (sysid, compid) with its own sequence number."""

    def __init__(self, sysid, compid):
        self.sysid = sysid
        self.compid = compid
        self.seq = 0

    def frame(self, msgid, payload):
        extra = CRC_EXTRA[msgid][0]
        n = len(payload)
        while n > 1 and payload[n - 1] == 0:
            n -= 1
        hdr = bytes((STX, n, 0, 0, self.seq, self.sysid, self.compid,
                     msgid & 0xFF, (msgid >> 8) & 0xFF, (msgid >> 16) & 0xFF))
        body = payload[:n]
        crc = crc16(hdr[1:])
        crc = crc16(body, crc)
        crc = crc16(bytes((extra,)), crc)
        self.seq = (self.seq + 1) & 0xFF
        return hdr + body + bytes((crc & 0xFF, crc >> 8))

    def heartbeat(self):
        # custom_mode u32, type, autopilot, base_mode, system_status, mavlink_version
        return self.frame(MSG_HEARTBEAT, struct.pack("<IBBBBB", 0, MAV_TYPE_CAMERA,
                                                     MAV_AUTOPILOT_INVALID, 0,
                                                     MAV_STATE_ACTIVE, 3))

    def obstacle(self, time_boot_ms, x, y, z, vx, vy, vz, radius, half_height,
                 sigma_pos, sigma_vel, sigma_radius, track_id, flags):
        return self.frame(MSG_SUR_OBSTACLE, struct.pack(
            "<IfffffffffffBB", time_boot_ms & 0xFFFFFFFF, x, y, z, vx, vy, vz, radius,
            half_height, sigma_pos, sigma_vel, sigma_radius, track_id & 0xFF, flags & 0xFF))


class Parser:
    """Byte-stream parser that yields (msgid, sysid, compid, fields) for ATTITUDE and
    LOCAL_POSITION_NED (and HEARTBEAT). A frame whose CRC fails, or a byte that starts no
    known frame, is dropped one byte at a time, so the parser resynchronises on garbage.
    ``errors`` counts the dropped starts."""

    FORMATS = {MSG_ATTITUDE: "<Iffffff", MSG_LOCAL_POSITION_NED: "<Iffffff",
               MSG_HEARTBEAT: "<IBBBBB"}
    MAX_BUF = 512

    def __init__(self):
        self.buf = bytearray()
        self.errors = 0

    def feed(self, data):
        out = []
        buf = self.buf
        buf.extend(data)
        i = 0
        n = len(buf)
        while True:
            while i < n and buf[i] != STX:
                i += 1
            if n - i < 12:
                break
            plen = buf[i + 1]
            signed = buf[i + 2] & 1
            total = 12 + plen + (13 if signed else 0)
            msgid = buf[i + 7] | (buf[i + 8] << 8) | (buf[i + 9] << 16)
            spec = CRC_EXTRA.get(msgid)
            if spec is None or msgid not in self.FORMATS or plen > spec[1] or buf[i + 2] & ~1:
                self.errors += 1
                i += 1
                continue
            if n - i < total:
                break
            crc = crc16(memoryview(buf)[i + 1:i + 10 + plen])
            crc = crc16(bytes((spec[0],)), crc)
            got = buf[i + 10 + plen] | (buf[i + 11 + plen] << 8)
            if crc != got:
                self.errors += 1
                i += 1
                continue
            payload = bytes(buf[i + 10:i + 10 + plen]) + bytes(spec[1] - plen)
            fields = struct.unpack(self.FORMATS[msgid], payload)
            out.append((msgid, buf[i + 5], buf[i + 6], fields))
            i += total
        if i:
            self.buf = buf[i:]
        if len(self.buf) > self.MAX_BUF:
            self.errors += 1
            self.buf = self.buf[-self.MAX_BUF:]
        return out
