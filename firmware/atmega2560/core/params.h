/*
 * params.h - the settings a ground station reads and sets with the MAVLink parameter
 * protocol; all MAV_PARAM_TYPE_REAL32, SI units, kept in EEPROM (two slots, slot.h).
 */
#ifndef SUR_PARAMS_H
#define SUR_PARAMS_H

#include <stdbool.h>
#include <stdint.h>

typedef enum {
    PARAM_WV_X_MIN = 0, /* work volume in W, m: mission items outside are rejected */
    PARAM_WV_X_MAX,
    PARAM_WV_Y_MIN,
    PARAM_WV_Y_MAX,
    PARAM_WV_Z_MIN,
    PARAM_WV_Z_MAX,
    PARAM_WP_RADIUS,    /* default acceptance radius of a waypoint, m */
    PARAM_CRUISE_SPD,   /* cruise speed, m/s */
    PARAM_COUNT
} param_id_t;

#define PARAM_NAME_LEN 16u
#define PARAMS_SLOT_BYTES (8u + 4u * 16u) /* header + room for 16 values */

typedef struct {
    float v[PARAM_COUNT];
    uint16_t base;   /* EEPROM address of slot A */
    int8_t slot;     /* slot of the stored values, -1 when none */
    uint8_t gen;
    bool dirty;      /* changed since stored */
    bool loaded;     /* the values came from EEPROM (false: defaults) */
} params_t;

/* Loads the newer valid slot at base, or the defaults. */
void params_init(params_t *p, uint16_t base);

static inline float params_get(const params_t *p, param_id_t id) { return p->v[id]; }

/* Index of the parameter named name (up to 16 chars, not necessarily NUL-terminated), or -1. */
int params_find(const char *name);

/* Copies the 16-char name of parameter i (NUL-padded, no terminator when 16 long). */
void params_name(uint8_t i, char out[PARAM_NAME_LEN]);

/* Why a value would be refused for parameter i: PARAMS_OK, PARAMS_ELIMITS (unknown i, not
 * finite, or outside the parameter's limits), PARAMS_EORDER (a work-volume minimum above its
 * maximum, or a maximum below its minimum). */
enum { PARAMS_OK = 0, PARAMS_ELIMITS = 1, PARAMS_EORDER = 2 };
int params_check(const params_t *p, uint8_t i, float v);

/* Sets parameter i. HAL_OK; -HAL_EINVAL when params_check refuses v (the value is then
 * unchanged). Persisted by params_poll. */
int params_set(params_t *p, uint8_t i, float v);

/* The limits of parameter i, for messages. */
void params_limits(uint8_t i, float *min, float *max);

/* Writes changed values to EEPROM when the queue has room for the whole record. */
void params_poll(params_t *p);

#endif /* SUR_PARAMS_H */
