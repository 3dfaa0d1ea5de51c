/*
 * fuzz_drive.h - the one driver behind the UART harnesses of the native core (host, camera,
 * IMU links; the MS5837 harness scripts the TWI bus instead, fuzz_ms5837.c).
 *
 * An input is turned into bytes on one UART of the native port, interleaved with simulated
 * time, from power-on (erased EEPROM) every time. Byte 0: bit 0 the mode, bit 1 the budget.
 *
 *   bit 0 clear: RAW mode. Then records of [ctl][chunk bytes...]: ctl's low 3 bits choose the
 *     chunk size (0..255 bytes; 0: time only), bits 3..5 the simulated time run after it
 *     (0 us .. 1 s), so framing, timeouts and half-received frames meet.
 *   bit 0 set: FRAMED mode (host and camera links). Records of [ctl][sel][len][payload]: the
 *     harness wraps the payload into a MAVLink 2 frame of one of the messages the firmware
 *     receives (sel's low 4 bits), with a correct CRC (so the fuzzer reaches the mission,
 *     parameter, command and signing state machines behind the CRC), sysid/compid from sel's
 *     high bits; ctl bits 0..2 choose the time run after it, bit 3 signs the frame (MAVLink
 *     2 signing, link id 0, with the key of the last SETUP_SIGNING this input sent and a
 *     timestamp one above the last, or above that SETUP_SIGNING's initial timestamp), bit 4
 *     with bit 3 reuses the last timestamp (a replay), bit 6 sends the payload as raw bytes
 *     instead, bit 7 flips the CRC.
 *
 *   On the IMU link (USART2) FRAMED mode wraps 8 payload bytes into a JY901 packet instead
 *   (0x55, type 0x50 + sel's low 4 bits, 8 data bytes, the sum checksum).
 *
 * Simulated time is what an execution costs (a 50 Hz tick with its main-loop pass is about
 * 2 us here): the waits an input asks for are capped per input, 2 s, or 20 s when byte 0's
 * bit 1 is set (the long timeouts: camera silence, the obstacle memory, the sensor retries);
 * after the input the tail runs, 0.3 s (an item's retry) or 2 s (the transfer's timeout).
 * Everything the robot sends is taken and dropped. The sanitizers (ASan, UBSan) are the
 * oracle. hil/fuzz_replay.py replays an input the same way through the plain native build.
 */
#ifndef SUR_FUZZ_DRIVE_H
#define SUR_FUZZ_DRIVE_H

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mav.h"
#include "native.h"
#include "sha256.h"

#define FUZZ_BUDGET_US 2000000u
#define FUZZ_BUDGET_LONG_US 20000000u
#define FUZZ_TAIL_US 300000u
#define FUZZ_TAIL_LONG_US 2000000u
static uint32_t fuzz_budget_us;

/* The signing state of an input: the key and timestamp of its last SETUP_SIGNING. */
static uint8_t fuzz_key[32];
static uint64_t fuzz_ts;

static const uint32_t fuzz_steps_us[8] = {0, 100, 1000, 5000, 20000, 100000, 300000, 1000000};
static const uint8_t fuzz_chunks[8] = {0, 1, 2, 4, 16, 32, 64, 255}; /* 0: time only */

/* The messages the firmware receives (mav.c's table), by id. */
static const uint32_t fuzz_msgids[16] = {
    MAVLINK_MSG_ID_HEARTBEAT, MAVLINK_MSG_ID_PARAM_REQUEST_READ, MAVLINK_MSG_ID_PARAM_REQUEST_LIST,
    MAVLINK_MSG_ID_PARAM_SET, MAVLINK_MSG_ID_MISSION_ITEM, MAVLINK_MSG_ID_MISSION_REQUEST,
    MAVLINK_MSG_ID_MISSION_SET_CURRENT, MAVLINK_MSG_ID_MISSION_REQUEST_LIST, MAVLINK_MSG_ID_MISSION_COUNT,
    MAVLINK_MSG_ID_MISSION_CLEAR_ALL, MAVLINK_MSG_ID_MISSION_ACK, MAVLINK_MSG_ID_MISSION_REQUEST_INT,
    MAVLINK_MSG_ID_MISSION_ITEM_INT, MAVLINK_MSG_ID_COMMAND_LONG, MAVLINK_MSG_ID_SUR_OBSTACLE,
    MAVLINK_MSG_ID_SETUP_SIGNING,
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

/* A wait the input asks for, within what is left of its budget. */
static void fuzz_wait(uint32_t us)
{
    if (us > fuzz_budget_us) {
        us = fuzz_budget_us;
    }
    fuzz_budget_us -= us;
    fuzz_run(us);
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

/* A MAVLink 2 frame around payload (len <= 255) with the CRC the receiver expects; signed
 * (sign: 1 new timestamp, 2 the last one again) with fuzz_key. */
static size_t fuzz_frame(uint8_t *out, uint32_t msgid, uint8_t sysid, uint8_t compid, uint8_t seq,
                         const uint8_t *payload, uint8_t len, int bad_crc, int sign)
{
    out[0] = 0xFD;
    out[1] = len;
    out[2] = sign ? MAVLINK_IFLAG_SIGNED : 0;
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
    size_t n = 12u + len;
    if (sign) {
        if (sign == 1) {
            fuzz_ts++;
        }
        uint8_t *sig = out + n;
        sig[0] = 0; /* link id */
        for (int k = 0; k < 6; k++) {
            sig[1 + k] = (uint8_t)(fuzz_ts >> (8 * k));
        }
        mavlink_sha256_ctx ctx;
        mavlink_sha256_init(&ctx);
        mavlink_sha256_update(&ctx, fuzz_key, sizeof fuzz_key);
        mavlink_sha256_update(&ctx, out, (uint32_t)n);
        mavlink_sha256_update(&ctx, sig, 7);
        mavlink_sha256_final_48(&ctx, sig + 7);
        n += MAVLINK_SIGNATURE_BLOCK_LEN;
    }
    return n;
}

/* A SETUP_SIGNING payload (zero-extended to its 42 bytes): its key and initial timestamp
 * sign what follows. */
static void fuzz_setup_signing(const uint8_t *payload, size_t len)
{
    uint8_t p[MAVLINK_MSG_ID_SETUP_SIGNING_LEN] = {0};
    memcpy(p, payload, len < sizeof p ? len : sizeof p);
    fuzz_ts = 0;
    for (int k = 0; k < 8; k++) {
        fuzz_ts |= (uint64_t)p[k] << (8 * k);
    }
    memcpy(fuzz_key, p + 10, sizeof fuzz_key);
}

static inline void fuzz_drive(uint8_t uart, const uint8_t *data, size_t size)
{
    native_eeprom_cut(-1, NATIVE_TEAR_NONE);
    native_power_on(1);
    native_tx_wake(0); /* the loop wakes on ticks, received bytes and empty rings: 3x faster */
    if (size == 0) {
        fuzz_run(20000u);
        return;
    }
    memset(fuzz_key, 0, sizeof fuzz_key);
    fuzz_ts = 0;
    const int framed = data[0] & 1u;
    const int long_run = (data[0] & 2u) != 0;
    fuzz_budget_us = long_run ? FUZZ_BUDGET_LONG_US : FUZZ_BUDGET_US;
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
            fuzz_wait(fuzz_steps_us[(ctl >> 3) & 7u]);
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
            uint8_t frame[12 + 255 + MAVLINK_SIGNATURE_BLOCK_LEN];
            const uint32_t msgid = fuzz_msgids[sel & 15u];
            const int sign = (ctl & 0x08u) ? ((ctl & 0x10u) ? 2 : 1) : 0;
            size_t n = fuzz_frame(frame, msgid, fuzz_sysids[(sel >> 4) & 3u], (sel & 0x40u) ? 1u : 190u, seq++,
                                  data + i, (uint8_t)len, ctl & 0x80u, sign);
            fuzz_feed(uart, frame, n);
            if (msgid == MAVLINK_MSG_ID_SETUP_SIGNING) {
                fuzz_setup_signing(data + i, len);
            }
        }
        i += len;
        fuzz_wait(fuzz_steps_us[ctl & 7u]);
    }
    fuzz_run(long_run ? FUZZ_TAIL_LONG_US : FUZZ_TAIL_US);
}

#endif /* SUR_FUZZ_DRIVE_H */
