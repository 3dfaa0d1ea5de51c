/* jy901.c - see jy901.h. */
#include "jy901.h"

#include <string.h>

#define G_MPS2 9.80665f
#define DEG2RAD 0.017453292519943295f
#define K_ACCEL (16.0f * G_MPS2 / 32768.0f)
#define K_RATE (2000.0f * DEG2RAD / 32768.0f)
#define K_ANGLE (180.0f * DEG2RAD / 32768.0f)

void jy901_init(jy901_t *j)
{
    memset(j, 0, sizeof *j);
}

static int16_t word(const uint8_t *p)
{
    return (int16_t)(uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

static bool sum_ok(const uint8_t *b)
{
    uint8_t s = 0;
    for (uint8_t i = 0; i < JY901_PACKET_LEN - 1u; i++) {
        s = (uint8_t)(s + b[i]);
    }
    return s == b[JY901_PACKET_LEN - 1u];
}

/* One checked packet: the body-frame values (mounting in jy901.h). */
static uint8_t decode(jy901_t *j, const uint8_t *b)
{
    const uint8_t *d = &b[2];
    switch (b[1]) {
    case 0x51:
        j->accel_mps2[0] = (float)word(&d[0]) * K_ACCEL;
        j->accel_mps2[1] = -(float)word(&d[2]) * K_ACCEL;
        j->accel_mps2[2] = -(float)word(&d[4]) * K_ACCEL;
        j->temp_c = (float)word(&d[6]) * 0.01f;
        return JY901_GOT_ACCEL;
    case 0x52:
        j->rate_rps[0] = (float)word(&d[0]) * K_RATE;
        j->rate_rps[1] = -(float)word(&d[2]) * K_RATE;
        j->rate_rps[2] = -(float)word(&d[4]) * K_RATE;
        return JY901_GOT_RATE;
    case 0x53:
        j->euler_rad[0] = (float)word(&d[0]) * K_ANGLE;
        j->euler_rad[1] = -(float)word(&d[2]) * K_ANGLE;
        j->euler_rad[2] = -(float)word(&d[4]) * K_ANGLE;
        return JY901_GOT_ANGLE;
    default:
        return 0; /* magnetometer, quaternion, ...: checked, not used */
    }
}

uint8_t jy901_feed(jy901_t *j, const uint8_t *data, uint8_t n)
{
    uint8_t got = 0;
    for (uint8_t i = 0; i < n; i++) {
        uint8_t c = data[i];
        if (j->n == 0 && c != 0x55u) {
            continue; /* hunting for a start byte */
        }
        j->buf[j->n++] = c;
        if (j->n < JY901_PACKET_LEN) {
            continue;
        }
        if (sum_ok(j->buf)) {
            got |= decode(j, j->buf);
            j->good++;
            j->n = 0;
            continue;
        }
        /* Bad checksum: the packet may have started at a later 0x55 inside the buffer. */
        j->bad++;
        uint8_t k = 1;
        while (k < JY901_PACKET_LEN && j->buf[k] != 0x55u) {
            k++;
        }
        j->n = (uint8_t)(JY901_PACKET_LEN - k);
        memmove(j->buf, &j->buf[k], j->n);
    }
    return got;
}

void jy901_setup_cmd(uint8_t i, uint8_t out[JY901_CMD_LEN])
{
    static const uint8_t cmds[JY901_SETUP_CMDS][3] = {
        {0x69, 0x88, 0xB5}, /* unlock */
        {0x03, 0x08, 0x00}, /* RRATE: 50 Hz */
        {0x02, 0x0E, 0x00}, /* RSW: acceleration, rate, angle (bits 1, 2, 3) */
        {0x04, 0x04, 0x00}, /* BAUD: 38400 */
        {0x00, 0x00, 0x00}, /* SAVE */
    };
    out[0] = 0xFF;
    out[1] = 0xAA;
    for (uint8_t k = 0; k < 3u; k++) {
        out[2 + k] = cmds[i < JY901_SETUP_CMDS ? i : JY901_SETUP_CMDS - 1u][k];
    }
}
