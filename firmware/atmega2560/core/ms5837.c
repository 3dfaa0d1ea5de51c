/* ms5837.c - see ms5837.h. */
#include "ms5837.h"
#include "hal.h"
#include "fmath.h"

#include <string.h>

#define CMD_RESET 0x1Eu
#define CMD_PROM 0xA0u
#define CMD_D1_4096 0x48u
#define CMD_D2_4096 0x58u
#define CMD_ADC 0x00u
#define RESET_MS 20u
#define CONV_MS 10u /* OSR 4096: 9.04 ms at most */
#define G_MPS2 9.80665f

void ms5837_init(ms5837_t *s, uint32_t now_ms)
{
    memset(s, 0, sizeof *s);
    s->state = MS_RESET;
    s->t_ms = now_ms;
}

uint8_t ms5837_crc4(const uint16_t prom[8])
{
    uint16_t n[8];
    memcpy(n, prom, sizeof n);
    n[0] &= 0x0FFFu;
    n[7] = 0;
    uint16_t rem = 0;
    for (uint8_t cnt = 0; cnt < 16u; cnt++) {
        uint16_t w = n[cnt >> 1];
        rem ^= (cnt & 1u) ? (uint16_t)(w & 0x00FFu) : (uint16_t)(w >> 8);
        for (uint8_t bit = 8; bit > 0; bit--) {
            rem = (rem & 0x8000u) ? (uint16_t)((rem << 1) ^ 0x3000u) : (uint16_t)(rem << 1);
        }
    }
    return (uint8_t)((rem >> 12) & 0x0Fu);
}

/* floor(a / 2^k) for signed a: an arithmetic shift, spelled out so it does not depend on
 * the compiler's choice for >> of a negative value (~a = -a - 1 >= 0 when a < 0). Not
 * inlined: each use is a 64-bit shift and a branch (456 B more flash inline). */
static F_NOINLINE int64_t fshr(int64_t a, uint8_t k)
{
    return a >= 0 ? (a >> k) : ~(~a >> k);
}

void ms5837_compensate(const uint16_t c[8], uint32_t d1, uint32_t d2, int32_t *temp_c100, int32_t *p_mbar10)
{
    /* dT and TEMP fit 32 bits for any calibration (|dT| < 2^24, |TEMP| < 2^18); their
     * products are widened */
    int32_t dT = (int32_t)d2 - ((int32_t)c[5] << 8);
    int32_t temp = 2000 + (int32_t)fshr((int64_t)dT * c[6], 23);
    int64_t off = ((int64_t)c[2] << 16) + fshr((int64_t)c[4] * dT, 7);
    int64_t sens = ((int64_t)c[1] << 15) + fshr((int64_t)c[3] * dT, 8);
    int64_t dt2 = (int64_t)dT * dT;
    int32_t ti;
    int64_t offi, sensi;
    int32_t d = temp - 2000;
    int64_t t2 = (int64_t)d * d;
    if (temp < 2000) {
        ti = (int32_t)fshr(3 * dt2, 33);
        offi = fshr(3 * t2, 1);
        sensi = fshr(5 * t2, 3);
        if (temp < -1500) {
            int32_t e = temp + 1500;
            int64_t t3 = (int64_t)e * e;
            offi += 7 * t3;
            sensi += 4 * t3;
        }
    } else {
        ti = (int32_t)fshr(2 * dt2, 37);
        offi = fshr(t2, 4);
        sensi = 0;
    }
    off -= offi;
    sens -= sensi;
    *temp_c100 = temp - ti;
    *p_mbar10 = (int32_t)fshr(fshr((int64_t)d1 * sens, 21) - off, 13);
}

static void fail(ms5837_t *s, uint32_t now_ms)
{
    if (s->fails < 255u) {
        s->fails++;
    }
    if (s->fails >= MS5837_FAIL_LIMIT) {
        s->failed = true;
    }
    s->state = MS_RESET;
    s->t_ms = now_ms;
}

static bool cmd(ms5837_t *s, uint8_t c, uint8_t nrx)
{
    if (hal_twi_start(MS5837_ADDR, &c, 1, nrx) != HAL_OK) {
        return false;
    }
    s->in_flight = true;
    return true;
}

static uint32_t adc24(const uint8_t *b)
{
    return ((uint32_t)b[0] << 16) | ((uint32_t)b[1] << 8) | b[2];
}

bool ms5837_poll(ms5837_t *s, uint32_t now_ms)
{
    uint8_t rx[HAL_TWI_MAX];
    if (s->in_flight) {
        uint8_t st = hal_twi_poll(rx);
        if (st == HAL_TWI_BUSY) {
            return false;
        }
        s->in_flight = false;
        if (st != HAL_TWI_DONE) {
            fail(s, now_ms);
            return false;
        }
        switch (s->state) { /* the transaction that just finished */
        case MS_RESET:
            s->state = MS_RESET_WAIT;
            s->t_ms = now_ms;
            return false;
        case MS_PROM:
            s->prom[s->prom_i] = (uint16_t)((rx[0] << 8) | rx[1]);
            if (++s->prom_i < 7u) {
                return false;
            }
            s->prom[7] = 0;
            if (ms5837_crc4(s->prom) != (s->prom[0] >> 12) || s->prom[1] == 0u || s->prom[1] == 0xFFFFu) {
                fail(s, now_ms);
                return false;
            }
            s->state = MS_CONV_D1;
            return false;
        case MS_CONV_D1:
            s->state = MS_WAIT_D1;
            s->t_ms = now_ms;
            return false;
        case MS_READ_D1:
            s->d1 = adc24(rx);
            if (s->d1 == 0) {
                fail(s, now_ms);
                return false;
            }
            s->state = MS_CONV_D2;
            return false;
        case MS_CONV_D2:
            s->state = MS_WAIT_D2;
            s->t_ms = now_ms;
            return false;
        case MS_READ_D2: {
            uint32_t d2 = adc24(rx);
            if (d2 == 0) {
                fail(s, now_ms);
                return false;
            }
            ms5837_compensate(s->prom, s->d1, d2, &s->temp_c100, &s->p_mbar10);
            s->fails = 0;
            s->failed = false;
            s->valid = true;
            s->t_read_ms = now_ms;
            if (s->readings < MS5837_SURFACE_SAMPLES) {
                s->p_sum_pa += (float)s->p_mbar10 * 10.0f;
                if (++s->readings == MS5837_SURFACE_SAMPLES) {
                    s->p_surface_pa = s->p_sum_pa / (float)MS5837_SURFACE_SAMPLES;
                }
            }
            s->state = MS_CONV_D1;
            return true;
        }
        default:
            return false;
        }
    }
    switch (s->state) { /* start the next transaction when its time has come */
    case MS_RESET:
        if ((uint32_t)(now_ms - s->t_ms) >= RESET_MS) { /* also the back-off after a failure */
            (void)cmd(s, CMD_RESET, 0);
        }
        break;
    case MS_RESET_WAIT:
        if ((uint32_t)(now_ms - s->t_ms) >= RESET_MS) {
            s->prom_i = 0;
            s->state = MS_PROM;
        }
        break;
    case MS_PROM:
        (void)cmd(s, (uint8_t)(CMD_PROM + 2u * s->prom_i), 2);
        break;
    case MS_CONV_D1:
        (void)cmd(s, CMD_D1_4096, 0);
        break;
    case MS_WAIT_D1:
        if ((uint32_t)(now_ms - s->t_ms) >= CONV_MS) {
            s->state = MS_READ_D1;
        }
        break;
    case MS_READ_D1:
    case MS_READ_D2:
        (void)cmd(s, CMD_ADC, 3);
        break;
    case MS_CONV_D2:
        (void)cmd(s, CMD_D2_4096, 0);
        break;
    case MS_WAIT_D2:
        if ((uint32_t)(now_ms - s->t_ms) >= CONV_MS) {
            s->state = MS_READ_D2;
        }
        break;
    }
    return false;
}

float ms5837_depth_m(const ms5837_t *s, float rho_kgm3)
{
    if (s->readings < MS5837_SURFACE_SAMPLES || !(rho_kgm3 > 0.0f)) {
        return 0.0f;
    }
    return ((float)s->p_mbar10 * 10.0f - s->p_surface_pa) / (rho_kgm3 * G_MPS2);
}

bool ms5837_ready(const ms5837_t *s)
{
    return s->readings >= MS5837_SURFACE_SAMPLES && !s->failed;
}
