/* ms5837_slave.c - see ms5837_slave.h. */
#include "ms5837_slave.h"

#include <string.h>

void ms5837_slave_init(ms5837_slave_t *s, const uint16_t prom[8])
{
    memset(s, 0, sizeof *s);
    memcpy(s->prom, prom, sizeof s->prom);
    s->present = true;
}

void ms5837_slave_set_raw(ms5837_slave_t *s, uint32_t d1, uint32_t d2)
{
    s->d1 = d1 & 0xFFFFFFu;
    s->d2 = d2 & 0xFFFFFFu;
}

void ms5837_slave_set_present(ms5837_slave_t *s, bool present)
{
    s->present = present;
}

/* Conversion time at most 2.2 us x OSR (datasheet); the OSR from the command's low bits. */
static uint64_t conv_us(uint8_t cmd)
{
    uint32_t osr = 256u << ((cmd & 0x0Fu) >> 1);
    return (uint64_t)osr * 22u / 10u;
}

static void settle(ms5837_slave_t *s, uint64_t now_us)
{
    if (s->conv && now_us >= s->busy_until_us) {
        s->adc = s->conv == 1 ? s->d1 : s->d2;
        s->adc_valid = true;
        s->conv = 0;
    }
}

bool ms5837_slave_start(ms5837_slave_t *s, uint8_t addr7, bool read, uint64_t now_us)
{
    if (!s->present || addr7 != MS5837_SLAVE_ADDR) {
        return false;
    }
    settle(s, now_us);
    if (read) {
        s->i_out = 0;
        s->n_out = 0;
        if (s->cmd == 0x00u) { /* ADC read */
            uint32_t v = (s->adc_valid && !s->conv) ? s->adc : 0u;
            s->adc_valid = false; /* a second read gives 0 */
            s->out[0] = (uint8_t)(v >> 16);
            s->out[1] = (uint8_t)(v >> 8);
            s->out[2] = (uint8_t)v;
            s->n_out = 3;
        } else if (s->cmd >= 0xA0u && s->cmd <= 0xAEu && !(s->cmd & 1u)) {
            uint16_t w = s->prom[(s->cmd - 0xA0u) >> 1];
            s->out[0] = (uint8_t)(w >> 8);
            s->out[1] = (uint8_t)w;
            s->n_out = 2;
        }
    }
    return true;
}

bool ms5837_slave_write(ms5837_slave_t *s, uint8_t b, uint64_t now_us)
{
    if (!s->present) {
        return false;
    }
    settle(s, now_us);
    s->cmd = b;
    if (b == 0x1Eu) { /* reset */
        s->conv = 0;
        s->adc_valid = false;
        s->busy_until_us = now_us + 2800u;
    } else if ((b >= 0x40u && b <= 0x4Au) || (b >= 0x50u && b <= 0x5Au)) {
        if (!(b & 1u)) {
            s->conv = (b < 0x50u) ? 1 : 2;
            s->adc_valid = false;
            s->busy_until_us = now_us + conv_us(b);
        }
    }
    return true;
}

uint8_t ms5837_slave_read(ms5837_slave_t *s, uint64_t now_us)
{
    (void)now_us;
    return s->i_out < s->n_out ? s->out[s->i_out++] : 0xFFu;
}

void ms5837_slave_stop(ms5837_slave_t *s)
{
    (void)s;
}
