/* mstore.c - see mstore.h. */
#include "mstore.h"
#include "hal.h"

#define MSTORE_MAGIC 0x4Du /* 'M' */

static uint16_t slot_addr(const mstore_t *s, uint8_t slot)
{
    return (uint16_t)(s->base + (slot ? MSTORE_SLOT_BYTES : 0u));
}

static void put24(uint8_t *p, int32_t v)
{
    uint32_t u = (uint32_t)v;
    p[0] = (uint8_t)u;
    p[1] = (uint8_t)(u >> 8);
    p[2] = (uint8_t)(u >> 16);
}

static int32_t get24(const uint8_t *p)
{
    uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16);
    if (u & 0x800000UL) {
        u |= 0xFF000000UL;
    }
    return (int32_t)u;
}

void mstore_encode(const mstore_item_t *it, uint8_t out[MSTORE_ITEM_BYTES])
{
    put24(&out[0], it->x_e4);
    put24(&out[3], it->y_e4);
    put24(&out[6], it->z_e4);
    out[9] = (uint8_t)it->hold_cs;
    out[10] = (uint8_t)(it->hold_cs >> 8);
    out[11] = (uint8_t)it->accept_mm;
    out[12] = (uint8_t)(it->accept_mm >> 8);
    out[13] = it->flags;
}

void mstore_decode(const uint8_t in[MSTORE_ITEM_BYTES], mstore_item_t *it)
{
    it->x_e4 = get24(&in[0]);
    it->y_e4 = get24(&in[3]);
    it->z_e4 = get24(&in[6]);
    it->hold_cs = (uint16_t)(in[9] | (in[10] << 8));
    it->accept_mm = (uint16_t)(in[11] | (in[12] << 8));
    it->flags = in[13];
}

static bool slot_valid(const mstore_t *s, uint8_t slot, slot_hdr_t *h)
{
    uint16_t a = slot_addr(s, slot);
    return slot_hdr_read(a, MSTORE_MAGIC, h) && h->count <= MSTORE_CAPACITY
        && slot_crc_eeprom((uint16_t)(a + SLOT_HDR_BYTES), (uint16_t)(h->count * MSTORE_ITEM_BYTES)) == h->data_crc;
}

void mstore_init(mstore_t *s, uint16_t base)
{
    slot_hdr_t ha = {0}, hb = {0};
    *s = (mstore_t){.base = base, .active = -1};
    bool va = slot_valid(s, 0, &ha);
    bool vb = slot_valid(s, 1, &hb);
    int pick = slot_pick(va, ha.gen, vb, hb.gen);
    if (pick >= 0) {
        const slot_hdr_t *h = pick ? &hb : &ha;
        s->active = (int8_t)pick;
        s->gen = h->gen;
        s->count = h->count;
    }
}

uint16_t mstore_count(const mstore_t *s)
{
    return s->active < 0 ? 0 : s->count;
}

int mstore_read(const mstore_t *s, uint16_t seq, mstore_item_t *it)
{
    if (seq >= mstore_count(s)) {
        return -HAL_EINVAL;
    }
    uint8_t b[MSTORE_ITEM_BYTES];
    hal_eeprom_read((uint16_t)(slot_addr(s, (uint8_t)s->active) + SLOT_HDR_BYTES + seq * MSTORE_ITEM_BYTES), b, sizeof b);
    mstore_decode(b, it);
    return HAL_OK;
}

int mstore_begin(mstore_t *s, uint16_t count)
{
    if (count > MSTORE_CAPACITY) {
        return -HAL_EINVAL;
    }
    if (s->state == MSTORE_COMMITTING) {
        return -HAL_ENOSPC; /* the previous commit must land first */
    }
    uint8_t slot = (s->active == 0) ? 1u : 0u;
    const uint8_t zero = 0; /* magic 0: the slot no longer holds a valid record */
    int r = hal_eeprom_write(slot_addr(s, slot), &zero, 1);
    if (r < 0) {
        return r;
    }
    s->state = MSTORE_WRITING;
    s->w_slot = slot;
    s->w_count = count;
    s->w_next = 0;
    s->w_crc = SLOT_CRC_INIT;
    return HAL_OK;
}

int mstore_append(mstore_t *s, const mstore_item_t *it)
{
    if (s->state != MSTORE_WRITING || s->w_next >= s->w_count
        || it->x_e4 > MSTORE_POS_MAX_E4 || it->x_e4 < -MSTORE_POS_MAX_E4
        || it->y_e4 > MSTORE_POS_MAX_E4 || it->y_e4 < -MSTORE_POS_MAX_E4
        || it->z_e4 > MSTORE_POS_MAX_E4 || it->z_e4 < -MSTORE_POS_MAX_E4) {
        return -HAL_EINVAL;
    }
    uint8_t b[MSTORE_ITEM_BYTES];
    mstore_encode(it, b);
    uint16_t a = (uint16_t)(slot_addr(s, s->w_slot) + SLOT_HDR_BYTES + s->w_next * MSTORE_ITEM_BYTES);
    int r = hal_eeprom_write(a, b, sizeof b);
    if (r < 0) {
        return r;
    }
    s->w_crc = slot_crc(s->w_crc, b, sizeof b);
    s->w_next++;
    return HAL_OK;
}

int mstore_commit(mstore_t *s)
{
    if (s->state != MSTORE_WRITING || s->w_next != s->w_count) {
        return -HAL_EINVAL;
    }
    slot_hdr_t h = {.magic = MSTORE_MAGIC, .gen = (uint8_t)(s->gen + 1u), .count = s->w_count, .data_crc = s->w_crc};
    int r = slot_hdr_queue(slot_addr(s, s->w_slot), &h);
    if (r < 0) {
        return r;
    }
    s->state = MSTORE_COMMITTING;
    return HAL_OK;
}

bool mstore_poll(mstore_t *s)
{
    if (s->state != MSTORE_COMMITTING || hal_eeprom_pending() != 0) {
        return false;
    }
    s->active = (int8_t)s->w_slot;
    s->gen = (uint8_t)(s->gen + 1u);
    s->count = s->w_count;
    s->state = MSTORE_IDLE;
    return true;
}

void mstore_abort(mstore_t *s)
{
    s->state = MSTORE_IDLE;
}
