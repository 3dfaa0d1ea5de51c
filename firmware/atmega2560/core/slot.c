/* slot.c - see slot.h. */
#include "slot.h"
#include "hal.h"
#include "mav.h" /* crc_accumulate: the MAVLink X.25 checksum */

uint16_t slot_crc(uint16_t crc, const uint8_t *p, uint16_t n)
{
    while (n--) {
        crc_accumulate(*p++, &crc);
    }
    return crc;
}

void slot_hdr_encode(const slot_hdr_t *h, uint8_t out[SLOT_HDR_BYTES])
{
    out[0] = h->magic;
    out[1] = h->gen;
    out[2] = (uint8_t)(h->count & 0xFFu);
    out[3] = (uint8_t)(h->count >> 8);
    out[4] = (uint8_t)(h->data_crc & 0xFFu);
    out[5] = (uint8_t)(h->data_crc >> 8);
    uint16_t c = slot_crc(SLOT_CRC_INIT, out, 6);
    out[6] = (uint8_t)(c & 0xFFu);
    out[7] = (uint8_t)(c >> 8);
}

int slot_hdr_queue(uint16_t addr, const slot_hdr_t *h)
{
    uint8_t b[SLOT_HDR_BYTES];
    slot_hdr_encode(h, b);
    if (hal_eeprom_write_free() < SLOT_HDR_BYTES) {
        return -HAL_ENOSPC;
    }
    (void)hal_eeprom_write((uint16_t)(addr + 1u), &b[1], SLOT_HDR_BYTES - 1u);
    (void)hal_eeprom_write(addr, &b[0], 1);
    return HAL_OK;
}

bool slot_hdr_read(uint16_t addr, uint8_t magic, slot_hdr_t *h)
{
    uint8_t b[SLOT_HDR_BYTES];
    hal_eeprom_read(addr, b, sizeof b);
    uint16_t c = slot_crc(SLOT_CRC_INIT, b, 6);
    if (b[0] != magic || magic == 0 || (uint16_t)(b[6] | (b[7] << 8)) != c) {
        return false;
    }
    h->magic = b[0];
    h->gen = b[1];
    h->count = (uint16_t)(b[2] | (b[3] << 8));
    h->data_crc = (uint16_t)(b[4] | (b[5] << 8));
    return true;
}

uint16_t slot_crc_eeprom(uint16_t addr, uint16_t n)
{
    uint16_t crc = SLOT_CRC_INIT;
    uint8_t b[16];
    while (n) {
        uint16_t k = n < sizeof b ? n : (uint16_t)sizeof b;
        hal_eeprom_read(addr, b, k);
        crc = slot_crc(crc, b, k);
        addr = (uint16_t)(addr + k);
        n = (uint16_t)(n - k);
    }
    return crc;
}

int slot_pick(bool valid_a, uint8_t gen_a, bool valid_b, uint8_t gen_b)
{
    if (valid_a && valid_b) {
        return (int8_t)(uint8_t)(gen_b - gen_a) > 0 ? 1 : 0;
    }
    if (valid_a) {
        return 0;
    }
    return valid_b ? 1 : -1;
}
