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
    /* attitude and depth PIDs: outputs in N m (roll, pitch, yaw) and N (depth) */
    PARAM_ROLL_P, PARAM_ROLL_I, PARAM_ROLL_D,
    PARAM_PITCH_P, PARAM_PITCH_I, PARAM_PITCH_D,
    PARAM_YAW_P, PARAM_YAW_I, PARAM_YAW_D,
    PARAM_DEPTH_P, PARAM_DEPTH_I, PARAM_DEPTH_D,
    PARAM_YAW_PID_EN,   /* 1: heading held by the yaw PID; 0: no yaw control (experiment 4.1) */
    PARAM_PID_D_HZ,     /* derivative filter cut-off, Hz */
    PARAM_BUOY_FF,      /* downward force that cancels the net buoyancy at depth, N */
    PARAM_MIX_TMAX,     /* thrust of one water-jet at full command, N */
    /* guidance */
    PARAM_GUIDE_SLOW_R, /* slow down within this distance of the point, m */
    PARAM_GUIDE_V_MIN,  /* slowest approach speed, m/s */
    PARAM_GUIDE_ROT,    /* self-rotation rate, rad/s */
    PARAM_GUIDE_TURN,   /* heading error up to which the robot swims at full speed, rad */
    PARAM_GUIDE_ACC_MIN, /* reached within radius - nav sigma, but at least this fraction of it */
    /* navigation */
    PARAM_NAV_M_EFF,    /* mass plus added mass in surge, kg */
    PARAM_NAV_K_LIN,    /* linear drag, N/(m/s) */
    PARAM_NAV_K_QUAD,   /* quadratic drag, N/(m/s)^2 */
    PARAM_NAV_TAU_T,    /* lag of a jet's thrust behind its command, s */
    PARAM_NAV_YAW0,     /* heading of the robot at the start, in W, rad */
    PARAM_NAV_DR_ERR,   /* dead-reckoning error per metre swum (1 sigma), m/m */
    PARAM_NAV_DR_ERR0,  /* position sigma at the start, m */
    PARAM_DEPTH_OFS,    /* the pressure sensor sits this far above the centre, m */
    PARAM_FLUID_RHO,    /* water density, kg/m^3 */
    /* failsafes */
    PARAM_FS_IMU_MS,    /* IMU silent this long: FAULT, ms */
    PARAM_FS_HOST_MS,   /* no ground-station HEARTBEAT this long: host link lost, ms */
    PARAM_FS_HOST_ACT,  /* on host link lost: 0 go on with the mission, 1 hold */
    /* telemetry rates, Hz (0: off) */
    PARAM_TEL_ATT_HZ,   /* ATTITUDE */
    PARAM_TEL_POS_HZ,   /* LOCAL_POSITION_NED (and ESTIMATOR_STATUS at 1/5 of it) */
    PARAM_TEL_SRV_HZ,   /* SERVO_OUTPUT_RAW */
    PARAM_TEL_PRS_HZ,   /* SCALED_PRESSURE */
    PARAM_TEL_CAM_HZ,   /* ATTITUDE + LOCAL_POSITION_NED to the camera */
    PARAM_IMU_AUTOCFG,  /* 1: configure a silent JY901 (9600 -> 38400 baud, 50 Hz) */
    PARAM_MIS_RETRIES,  /* mission upload: requests again for an item at most */
    PARAM_MIS_TIMEOUT,  /* mission upload: the transfer's timeout, s */
    /* obstacle avoidance (avoid.h) */
    PARAM_AVOID_MODE,   /* 0 none, 1 timing (the paper), 2 immediate */
    PARAM_AVOID_K,      /* timing: start when the time to the zone is AVOID_K * max(tL, tR) */
    PARAM_AVOID_KSIG,   /* the cone is inflated by AVOID_KSIG * the obstacle's velocity sigma */
    PARAM_AVOID_W_MAX,  /* the turn's rate limit, rad/s: fit to the closed-loop turns (bench.avoidance) */
    PARAM_AVOID_A_MAX,  /* the turn's angular acceleration, rad/s^2: the same fit */
    PARAM_COUNT
} param_id_t;

#define PARAM_NAME_LEN 16u
#define PARAMS_SLOT_BYTES (8u + 4u * 54u) /* header + room for 54 values (the signing record follows) */

typedef struct {
    float v[PARAM_COUNT];
    uint16_t base;   /* EEPROM address of slot A */
    int8_t slot;     /* slot of the stored values, -1 when none */
    uint8_t gen;
    bool dirty;      /* changed since stored */
    bool loaded;     /* the values came from EEPROM (false: defaults) */
    /* a record being written: 0 idle, 1 streaming the values, 2 the header to queue */
    uint8_t w_state, w_slot;
    uint16_t w_off, w_crc;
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

/* Writes changed values to EEPROM: the older slot invalidated, the values streamed as the
 * queue has room, the header last (slot.h). A change during a write is written next. */
void params_poll(params_t *p);

#endif /* SUR_PARAMS_H */
