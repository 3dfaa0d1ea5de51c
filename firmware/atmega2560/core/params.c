/* params.c - see params.h. */
#include "params.h"
#include "hal.h"
#include "slot.h"

#include <math.h>
#include "fmath.h"
#include <string.h>

#define PARAMS_MAGIC 0x50u /* 'P' */

typedef struct {
    char name[PARAM_NAME_LEN];
    float def, min, max;
} param_def_t;

/* The paper's pool: 3.0 x 2.0 x 0.6 m with the start (the origin of W) at a corner. */
static const SUR_FLASH param_def_t defs[PARAM_COUNT] = {
    [PARAM_WV_X_MIN] = {"WV_X_MIN", 0.0f, -100.0f, 100.0f},
    [PARAM_WV_X_MAX] = {"WV_X_MAX", 3.0f, -100.0f, 100.0f},
    [PARAM_WV_Y_MIN] = {"WV_Y_MIN", 0.0f, -100.0f, 100.0f},
    [PARAM_WV_Y_MAX] = {"WV_Y_MAX", 2.0f, -100.0f, 100.0f},
    [PARAM_WV_Z_MIN] = {"WV_Z_MIN", 0.0f, -1.0f, 100.0f},
    [PARAM_WV_Z_MAX] = {"WV_Z_MAX", 0.6f, 0.0f, 100.0f},
    [PARAM_WP_RADIUS] = {"WP_RADIUS", 0.10f, 0.01f, 5.0f},
    [PARAM_CRUISE_SPD] = {"CRUISE_SPD", 0.15f, 0.0f, 1.0f},
};

typedef char params_fit_slot[(8u + 4u * PARAM_COUNT <= PARAMS_SLOT_BYTES) ? 1 : -1];

static uint16_t slot_addr(const params_t *p, uint8_t slot)
{
    return (uint16_t)(p->base + (slot ? PARAMS_SLOT_BYTES : 0u));
}

static void encode(const params_t *p, uint8_t out[4u * PARAM_COUNT])
{
    for (uint8_t i = 0; i < PARAM_COUNT; i++) {
        uint32_t u;
        memcpy(&u, &p->v[i], 4);
        out[4 * i + 0] = (uint8_t)u;
        out[4 * i + 1] = (uint8_t)(u >> 8);
        out[4 * i + 2] = (uint8_t)(u >> 16);
        out[4 * i + 3] = (uint8_t)(u >> 24);
    }
}

static bool read_slot(const params_t *p, uint8_t slot, slot_hdr_t *h)
{
    uint16_t a = slot_addr(p, slot);
    return slot_hdr_read(a, PARAMS_MAGIC, h) && h->count == PARAM_COUNT
        && slot_crc_eeprom((uint16_t)(a + SLOT_HDR_BYTES), 4u * PARAM_COUNT) == h->data_crc;
}

void params_init(params_t *p, uint16_t base)
{
    memset(p, 0, sizeof *p);
    p->base = base;
    p->slot = -1;
    for (uint8_t i = 0; i < PARAM_COUNT; i++) {
        p->v[i] = defs[i].def;
    }
    slot_hdr_t ha = {0}, hb = {0};
    bool va = read_slot(p, 0, &ha), vb = read_slot(p, 1, &hb);
    int pick = slot_pick(va, ha.gen, vb, hb.gen);
    if (pick < 0) {
        return;
    }
    uint8_t b[4u * PARAM_COUNT];
    hal_eeprom_read((uint16_t)(slot_addr(p, (uint8_t)pick) + SLOT_HDR_BYTES), b, sizeof b);
    for (uint8_t i = 0; i < PARAM_COUNT; i++) {
        uint32_t u = (uint32_t)b[4 * i] | ((uint32_t)b[4 * i + 1] << 8) | ((uint32_t)b[4 * i + 2] << 16)
                   | ((uint32_t)b[4 * i + 3] << 24);
        float v;
        memcpy(&v, &u, 4);
        /* A stored value outside today's limits (firmware changed) falls back to the default. */
        if (f_isfinite(v) && v >= defs[i].min && v <= defs[i].max) {
            p->v[i] = v;
        }
    }
    p->slot = (int8_t)pick;
    p->gen = pick ? hb.gen : ha.gen;
    p->loaded = true;
}

int params_find(const char *name)
{
    for (uint8_t i = 0; i < PARAM_COUNT; i++) {
        uint8_t k = 0;
        while (k < PARAM_NAME_LEN && defs[i].name[k] == name[k] && name[k] != '\0') {
            k++;
        }
        /* Equal through 16 chars, or both ended at the same place. */
        if (k == PARAM_NAME_LEN || defs[i].name[k] == name[k]) {
            return i;
        }
    }
    return -1;
}

void params_name(uint8_t i, char out[PARAM_NAME_LEN])
{
    for (uint8_t k = 0; k < PARAM_NAME_LEN; k++) {
        out[k] = i < PARAM_COUNT ? defs[i].name[k] : '\0';
    }
}

void params_limits(uint8_t i, float *min, float *max)
{
    *min = i < PARAM_COUNT ? defs[i].min : 0.0f;
    *max = i < PARAM_COUNT ? defs[i].max : 0.0f;
}

int params_check(const params_t *p, uint8_t i, float v)
{
    if (i >= PARAM_COUNT || !f_isfinite(v) || v < defs[i].min || v > defs[i].max) {
        return PARAMS_ELIMITS;
    }
    if (i <= PARAM_WV_Z_MAX) { /* the work volume: pairs (min, max) */
        bool is_min = ((i - PARAM_WV_X_MIN) & 1u) == 0;
        if (is_min ? v > p->v[i + 1u] : v < p->v[i - 1u]) {
            return PARAMS_EORDER;
        }
    }
    return PARAMS_OK;
}

int params_set(params_t *p, uint8_t i, float v)
{
    if (params_check(p, i, v) != PARAMS_OK) {
        return -HAL_EINVAL;
    }
    if (memcmp(&p->v[i], &v, sizeof v) != 0) {
        p->v[i] = v;
        p->dirty = true;
    }
    return HAL_OK;
}

void params_poll(params_t *p)
{
    if (!p->dirty) {
        return;
    }
    /* Whole record or nothing: invalidation + data + header queued in one go, header last. */
    if (hal_eeprom_write_free() < 1u + 4u * PARAM_COUNT + SLOT_HDR_BYTES) {
        return;
    }
    uint8_t slot = (p->slot == 0) ? 1u : 0u;
    uint8_t data[4u * PARAM_COUNT];
    encode(p, data);
    slot_hdr_t h = {.magic = PARAMS_MAGIC, .gen = (uint8_t)(p->gen + 1u), .count = PARAM_COUNT,
                    .data_crc = slot_crc(SLOT_CRC_INIT, data, sizeof data)};
    const uint8_t zero = 0;
    uint16_t a = slot_addr(p, slot);
    (void)hal_eeprom_write(a, &zero, 1);
    (void)hal_eeprom_write((uint16_t)(a + SLOT_HDR_BYTES), data, sizeof data);
    (void)slot_hdr_queue(a, &h); /* room for all three was checked above */
    p->slot = (int8_t)slot;
    p->gen = h.gen;
    p->dirty = false;
}
