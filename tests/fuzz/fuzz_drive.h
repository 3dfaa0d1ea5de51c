/*
 * fuzz_drive.h - the one driver behind every libFuzzer harness of the native core.
 *
 * An input is turned into bytes on one UART of the native port, interleaved with simulated
 * time, from power-on (erased EEPROM) every time:
 *
 *   byte 0, bit 0 clear: RAW mode. Then records of [ctl][chunk bytes...]: ctl's low 3 bits
 *     choose the chunk size (0..255 bytes; 0: time only), bits 3..5 the simulated time run
 *     after it (0 us .. 1 s), so framing, timeouts and half-received frames meet.
 *   byte 0, bit 0 set: FRAMED mode (host and camera links). Records of [ctl][sel][len][payload]:
 *     the harness wraps the payload into a MAVLink 2 frame of one of the messages the
 *     firmware receives (sel's low 4 bits), with a correct CRC (so the fuzzer reaches the
 *     mission, parameter and command state machines behind the CRC), sysid/compid from
 *     sel's high bits; ctl bits 0..2 choose the time run after it, bit 6 sends the payload
 *     as raw bytes instead, bit 7 flips the CRC.
 *
 *   On the IMU link (USART2) FRAMED mode wraps 8 payload bytes into a JY901 packet instead
 *   (0x55, type 0x50 + sel's low 4 bits, 8 data bytes, the sum checksum).
 *
 * After the input, 2 s more run (the protocol's timeouts fire). Everything the robot sends
 * is taken and dropped. The sanitizers (ASan, UBSan) are the oracle.
 * hil/fuzz_replay.py replays an input the same way through the plain native build.
 */
#ifndef SUR_FUZZ_DRIVE_H
#define SUR_FUZZ_DRIVE_H

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mav.h"
#include "native.h"

static const uint32_t fuzz_steps_us[8] = {0, 100, 1000, 5000, 20000, 100000, 300000, 1000000};
static const uint8_t fuzz_chunks[8] = {0, 1, 2, 4, 16, 32, 64, 255}; /* 0: time only */

/* The messages the firmware receives (mav.c's table), by id. */
static const uint32_t fuzz_msgids[16] = {
    MAVLINK_MSG_ID_HEARTBEAT, MAVLINK_MSG_ID_PARAM_REQUEST_READ, MAVLINK_MSG_ID_PARAM_REQUEST_LIST,
    MAVLINK_MSG_ID_PARAM_SET, MAVLINK_MSG_ID_MISSION_ITEM, MAVLINK_MSG_ID_MISSION_REQUEST,
    MAVLINK_MSG_ID_MISSION_SET_CURRENT, MAVLINK_MSG_ID_MISSION_REQUEST_LIST, MAVLINK_MSG_ID_MISSION_COUNT,
    MAVLINK_MSG_ID_MISSION_CLEAR_ALL, MAVLINK_MSG_ID_MISSION_ACK, MAVLINK_MSG_ID_MISSION_REQUEST_INT,
    MAVLINK_MSG_ID_MISSION_ITEM_INT, MAVLINK_MSG_ID_COMMAND_LONG, MAVLINK_MSG_ID_SUR_OBSTACLE,
    MAVLINK_MSG_ID_MISSION_ITEM_INT, /* the most useful one twice */
};
static const uint8_t fuzz_sysids[4] = {255, 1, 0, 42};

static void fuzz_drain(void)
{
    uint8_t sink[4096];
    for (uint8_t u = 0; u < 3; u++) {
        while (native_take(u, sink, sizeof sink) == sizeof sink) {
        }
    }
}

static void fuzz_run(uint32_t us)
{
    /* In slices, so the host link's output never overflows the port's 16 KiB wire. */
    while (us) {
        uint32_t n = us > 100000u ? 100000u : us;
        native_run_us(n);
        fuzz_drain();
        us -= n;
    }
}

static void fuzz_feed(uint8_t uart, const uint8_t *p, size_t n)
{
    while (n) {
        size_t k = native_feed(uart, p, n);
        p += k;
        n -= k;
        if (n) {
            fuzz_run(10000u); /* the wire is full: let it drain */
        }
    }
}

/* A MAVLink 2 frame around payload (len <= 255) with the CRC the receiver expects. */
static size_t fuzz_frame(uint8_t *out, uint32_t msgid, uint8_t sysid, uint8_t compid, uint8_t seq,
                         const uint8_t *payload, uint8_t len, int bad_crc)
{
    out[0] = 0xFD;
    out[1] = len;
    out[2] = 0;
    out[3] = 0;
    out[4] = seq;
    out[5] = sysid;
    out[6] = compid;
    out[7] = (uint8_t)(msgid & 0xFF);
    out[8] = (uint8_t)((msgid >> 8) & 0xFF);
    out[9] = (uint8_t)((msgid >> 16) & 0xFF);
    memcpy(out + 10, payload, len);
    uint16_t crc = crc_calculate(out + 1, (uint16_t)(9u + len));
    const mavlink_msg_entry_t *e = mavlink_get_msg_entry(msgid);
    crc_accumulate(e ? e->crc_extra : 0, &crc);
    if (bad_crc) {
        crc ^= 0x0100u;
    }
    out[10 + len] = (uint8_t)(crc & 0xFF);
    out[11 + len] = (uint8_t)(crc >> 8);
    return 12u + len;
}

static void fuzz_drive(uint8_t uart, const uint8_t *data, size_t size)
{
    native_eeprom_cut(-1, NATIVE_TEAR_NONE);
    native_power_on(1);
    if (size == 0) {
        fuzz_run(20000u);
        return;
    }
    const int framed = data[0] & 1u;
    size_t i = 1;
    uint8_t seq = 0;
    while (i < size) {
        uint8_t ctl = data[i++];
        if (!framed) {
            size_t n = fuzz_chunks[ctl & 7u];
            if (n > size - i) {
                n = size - i;
            }
            fuzz_feed(uart, data + i, n);
            i += n;
            fuzz_run(fuzz_steps_us[(ctl >> 3) & 7u]);
            continue;
        }
        uint8_t sel = i < size ? data[i++] : 0;
        size_t len = i < size ? data[i++] : 0;
        if (len > size - i) {
            len = size - i;
        }
        if (ctl & 0x40u) {
            fuzz_feed(uart, data + i, len);
        } else if (uart == 2) {
            uint8_t pkt[11] = {0x55, (uint8_t)(0x50u + (sel & 15u))};
            memcpy(pkt + 2, data + i, len < 8 ? len : 8);
            uint8_t sum = 0;
            for (int k = 0; k < 10; k++) {
                sum = (uint8_t)(sum + pkt[k]);
            }
            pkt[10] = (ctl & 0x80u) ? (uint8_t)~sum : sum;
            fuzz_feed(uart, pkt, sizeof pkt);
        } else {
            uint8_t frame[12 + 255];
            size_t n = fuzz_frame(frame, fuzz_msgids[sel & 15u], fuzz_sysids[(sel >> 4) & 3u],
                                  (sel & 0x40u) ? 1u : 190u, seq++, data + i, (uint8_t)len, ctl & 0x80u);
            fuzz_feed(uart, frame, n);
        }
        i += len;
        fuzz_run(fuzz_steps_us[ctl & 7u]);
    }
    fuzz_run(2000000u);
}

#endif /* SUR_FUZZ_DRIVE_H */
