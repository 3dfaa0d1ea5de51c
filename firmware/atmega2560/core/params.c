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
    [PARAM_ROLL_P] = {"ROLL_P", 1.0f, 0.0f, 100.0f},
    [PARAM_ROLL_I] = {"ROLL_I", 0.0f, 0.0f, 100.0f},
    [PARAM_ROLL_D] = {"ROLL_D", 0.2f, 0.0f, 100.0f},
    [PARAM_PITCH_P] = {"PITCH_P", 1.0f, 0.0f, 100.0f},
    [PARAM_PITCH_I] = {"PITCH_I", 0.0f, 0.0f, 100.0f},
    [PARAM_PITCH_D] = {"PITCH_D", 0.2f, 0.0f, 100.0f},
    [PARAM_YAW_P] = {"YAW_P", 0.6f, 0.0f, 100.0f},
    [PARAM_YAW_I] = {"YAW_I", 0.05f, 0.0f, 100.0f},
    [PARAM_YAW_D] = {"YAW_D", 0.4f, 0.0f, 100.0f},
    [PARAM_DEPTH_P] = {"DEPTH_P", 20.0f, 0.0f, 1000.0f},
    [PARAM_DEPTH_I] = {"DEPTH_I", 2.0f, 0.0f, 1000.0f},
    [PARAM_DEPTH_D] = {"DEPTH_D", 15.0f, 0.0f, 1000.0f},
    [PARAM_YAW_PID_EN] = {"YAW_PID_EN", 1.0f, 0.0f, 1.0f},
    [PARAM_PID_D_HZ] = {"PID_D_HZ", 5.0f, 0.0f, 25.0f},
    [PARAM_BUOY_FF] = {"BUOY_FF", 0.8f, -20.0f, 20.0f},
    [PARAM_MIX_TMAX] = {"MIX_TMAX", 2.0f, 0.1f, 50.0f},
    [PARAM_GUIDE_SLOW_R] = {"GUIDE_SLOW_R", 0.3f, 0.0f, 10.0f},
    [PARAM_GUIDE_V_MIN] = {"GUIDE_V_MIN", 0.03f, 0.0f, 1.0f},
    [PARAM_GUIDE_ROT] = {"GUIDE_ROT", 0.6f, 0.05f, 3.0f},
    [PARAM_GUIDE_TURN] = {"GUIDE_TURN", 0.5f, 0.02f, 1.57f},
    [PARAM_GUIDE_ACC_MIN] = {"GUIDE_ACC_MIN", 0.5f, 0.05f, 1.0f},
    [PARAM_NAV_M_EFF] = {"NAV_M_EFF", 12.0f, 0.1f, 100.0f},
    [PARAM_NAV_K_LIN] = {"NAV_K_LIN", 2.0f, 0.0f, 1000.0f},
    [PARAM_NAV_K_QUAD] = {"NAV_K_QUAD", 50.0f, 0.0f, 1000.0f},
    [PARAM_NAV_TAU_T] = {"NAV_TAU_T", 0.15f, 0.0f, 5.0f},
    [PARAM_NAV_YAW0] = {"NAV_YAW0", 0.0f, -3.1416f, 3.1416f},
    [PARAM_NAV_DR_ERR] = {"NAV_DR_ERR", 0.015f, 0.0f, 1.0f},
    [PARAM_NAV_DR_ERR0] = {"NAV_DR_ERR0", 0.02f, 0.0f, 10.0f},
    [PARAM_DEPTH_OFS] = {"DEPTH_OFS", 0.0f, -1.0f, 1.0f},
    [PARAM_FLUID_RHO] = {"FLUID_RHO", 997.0f, 900.0f, 1100.0f},
    [PARAM_FS_IMU_MS] = {"FS_IMU_MS", 500.0f, 100.0f, 5000.0f},
    [PARAM_FS_HOST_MS] = {"FS_HOST_MS", 3000.0f, 500.0f, 60000.0f},
    [PARAM_FS_HOST_ACT] = {"FS_HOST_ACT", 0.0f, 0.0f, 1.0f},
    [PARAM_TEL_ATT_HZ] = {"TEL_ATT_HZ", 10.0f, 0.0f, 50.0f},
    [PARAM_TEL_POS_HZ] = {"TEL_POS_HZ", 10.0f, 0.0f, 50.0f},
    [PARAM_TEL_SRV_HZ] = {"TEL_SRV_HZ", 5.0f, 0.0f, 50.0f},
    [PARAM_TEL_PRS_HZ] = {"TEL_PRS_HZ", 2.0f, 0.0f, 50.0f},
    [PARAM_TEL_CAM_HZ] = {"TEL_CAM_HZ", 10.0f, 0.0f, 50.0f},
    [PARAM_IMU_AUTOCFG] = {"IMU_AUTOCFG", 1.0f, 0.0f, 1.0f},
    [PARAM_MIS_RETRIES] = {"MIS_RETRIES", 5.0f, 1.0f, 50.0f},
    [PARAM_MIS_TIMEOUT] = {"MIS_TIMEOUT", 1.5f, 0.5f, 30.0f},
    [PARAM_AVOID_MODE] = {"AVOID_MODE", 1.0f, 0.0f, 2.0f},
    [PARAM_AVOID_K] = {"AVOID_K", 2.5f, 1.0f, 10.0f},
    [PARAM_AVOID_KSIG] = {"AVOID_KSIG", 2.0f, 0.0f, 5.0f},
    [PARAM_AVOID_W_MAX] = {"AVOID_W_MAX", 0.6f, 0.05f, 5.0f},
    [PARAM_AVOID_A_MAX] = {"AVOID_A_MAX", 0.6f, 0.05f, 20.0f},
};

typedef char params_fit_slot[(8u + 4u * PARAM_COUNT <= PARAMS_SLOT_BYTES) ? 1 : -1];

static uint16_t slot_addr(const params_t *p, uint8_t slot)
{
    return (uint16_t)(p->base + (slot ? PARAMS_SLOT_BYTES : 0u));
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
    const uint16_t data_len = 4u * PARAM_COUNT;
    if (p->w_state == 0) {
        if (!p->dirty || hal_eeprom_write_free() < 1u) {
            return;
        }
        p->w_slot = (p->slot == 0) ? 1u : 0u;
        const uint8_t zero = 0;
        (void)hal_eeprom_write(slot_addr(p, p->w_slot), &zero, 1);
        p->w_state = 1;
        p->w_off = 0;
        p->w_crc = SLOT_CRC_INIT;
        p->dirty = false;
    }
    if (p->w_state == 1) {
        uint16_t base = (uint16_t)(slot_addr(p, p->w_slot) + SLOT_HDR_BYTES);
        while (p->w_off < data_len) {
            uint16_t room = hal_eeprom_write_free();
            if (room == 0) {
                return;
            }
            uint8_t chunk[8];
            uint8_t k = 0;
            while (k < sizeof chunk && k < room && p->w_off + k < data_len) {
                uint16_t b = (uint16_t)(p->w_off + k);
                uint32_t u;
                memcpy(&u, &p->v[b / 4u], 4);
                chunk[k++] = (uint8_t)(u >> (8u * (b % 4u)));
            }
            (void)hal_eeprom_write((uint16_t)(base + p->w_off), chunk, k);
            p->w_crc = slot_crc(p->w_crc, chunk, k);
            p->w_off = (uint16_t)(p->w_off + k);
        }
        p->w_state = 2;
    }
    slot_hdr_t h = {.magic = PARAMS_MAGIC, .gen = (uint8_t)(p->gen + 1u), .count = PARAM_COUNT, .data_crc = p->w_crc};
    if (slot_hdr_queue(slot_addr(p, p->w_slot), &h) == HAL_OK) {
        p->slot = (int8_t)p->w_slot;
        p->gen = h.gen;
        p->w_state = 0;
    }
}
