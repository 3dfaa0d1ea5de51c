/* TE MS5837-30BA I2C slave model: see ms5837_slave.h. */
#include "ms5837_slave.h"

#include <string.h>

static const uint32_t conv_us[6] = {600u, 1170u, 2280u, 4540u, 9040u, 18080u};

uint32_t ms5837_slave_conversion_us(uint8_t osr_index)
{
    return osr_index < 6u ? conv_us[osr_index] : conv_us[5];
}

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
    if (!present) {
        s->addressed = false;
        s->in_write = false;
    }
}

static void prepare(ms5837_slave_t *s, uint32_t value, uint8_t len)
{
    s->out_len = len;
    s->out_pos = 0;
    for (uint8_t i = 0; i < len; i++) {
        s->out[i] = (uint8_t)(value >> (8u * (len - 1u - i)));
    }
}

static void finish_conversion(ms5837_slave_t *s, uint64_t now_us)
{
    if (s->conv_kind != 0u && now_us >= s->conv_done_us) {
        s->conv_kind = 0u;
        s->result_valid = true;
    }
}

bool ms5837_slave_start(ms5837_slave_t *s, uint8_t addr7, bool read, uint64_t now_us)
{
    s->addressed = false;
    s->in_write = false;
    if (!s->present || addr7 != MS5837_SLAVE_ADDR7 || now_us < s->busy_until_us) {
        return false;
    }
    s->addressed = true;
    s->in_write = !read;
    if (read) {
        s->out_pos = 0; /* a read transfer returns what the last command prepared */
    }
    return true;
}

bool ms5837_slave_write(ms5837_slave_t *s, uint8_t cmd, uint64_t now_us)
{
    if (!s->present || !s->addressed || !s->in_write) {
        return false;
    }
    s->in_write = false; /* one command byte per transfer; further bytes are ignored */
    finish_conversion(s, now_us);
    if (cmd == 0x1Eu) {
        s->busy_until_us = now_us + MS5837_RESET_US;
        s->conv_kind = 0u;
        s->result_valid = false;
        s->out_len = 0u;
    } else if (cmd >= 0xA0u && cmd <= 0xAEu && (cmd & 1u) == 0u) {
        prepare(s, s->prom[(cmd - 0xA0u) >> 1], 2u);
    } else if ((cmd >= 0x40u && cmd <= 0x4Au && (cmd & 1u) == 0u) ||
               (cmd >= 0x50u && cmd <= 0x5Au && (cmd & 1u) == 0u)) {
        uint8_t osr = (uint8_t)((cmd & 0x0Fu) >> 1);
        s->conv_kind = cmd < 0x50u ? 1u : 2u;
        s->conv_value = cmd < 0x50u ? s->d1 : s->d2;
        s->conv_done_us = now_us + conv_us[osr];
        s->result_valid = false;
        s->out_len = 0u;
    } else if (cmd == 0x00u) {
        if (s->result_valid) {
            prepare(s, s->conv_value, 3u);
            s->result_valid = false; /* a second read gives 0 */
        } else {
            prepare(s, 0u, 3u);      /* not converted yet (or no conversion): 0 */
        }
    }
    return true;
}

uint8_t ms5837_slave_read(ms5837_slave_t *s, uint64_t now_us)
{
    (void)now_us;
    if (!s->present || !s->addressed || s->in_write || s->out_pos >= s->out_len) {
        return 0u;
    }
    uint8_t b = s->out[s->out_pos++];
    if (s->out_pos >= s->out_len) {
        s->out_len = 0u; /* read once */
    }
    return b;
}

void ms5837_slave_stop(ms5837_slave_t *s)
{
    s->addressed = false;
    s->in_write = false;
}

/* The PROM's CRC-4 as the factory writes it (datasheet; SENSORS.md). */
static uint16_t factory_crc4(const uint16_t prom[8])
{
    uint16_t n[8];
    memcpy(n, prom, sizeof n);
    n[0] &= 0x0FFFu;
    n[7] = 0;
    uint16_t rem = 0;
    for (int cnt = 0; cnt < 16; cnt++) {
        rem ^= (cnt & 1) ? (uint16_t)(n[cnt >> 1] & 0x00FFu) : (uint16_t)(n[cnt >> 1] >> 8);
        for (int b = 8; b > 0; b--) {
            rem = (rem & 0x8000u) ? (uint16_t)((rem << 1) ^ 0x3000u) : (uint16_t)(rem << 1);
        }
    }
    return (uint16_t)((rem >> 12) & 0x0Fu);
}

void ms5837_slave_init_datasheet(ms5837_slave_t *s)
{
    uint16_t prom[8] = {0x0C << 5, 34982, 36352, 20328, 22354, 26646, 26146, 0};
    prom[0] = (uint16_t)(prom[0] | (factory_crc4(prom) << 12));
    ms5837_slave_init(s, prom);
    ms5837_slave_set_raw(s, 4958179u, 6815414u);
}
