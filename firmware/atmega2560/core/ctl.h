/*
 * ctl.h - the 50 Hz control step: sensors -> navigation -> guidance -> PID -> mixer ->
 * actuator pulses, the modes, and the sensor failsafes.
 *
 * Modes (SUR_MODE): IDLE (thrusters neutral), MISSION (guidance through the stored mission),
 * HOLD (heading, depth and station at the point where it was paused), DONE (after the last
 * item: thrusters neutral, the robot surfaces on its buoyancy), FAULT (a sensor failed while
 * swimming: thrusters neutral, so the robot surfaces; it stays there until disarmed).
 * Wrench: surge Fx = drag(v_sp) + m_eff (v_sp - u) / CTL_SPEED_TAU_S (feedforward through
 * the navigation's drag law, plus a pull towards the set speed); sway 0; Fz from the depth
 * PID plus BUOY_FF; Mx, My from the roll and pitch PIDs towards level; Mz from the yaw PID
 * (off with YAW_PID_EN 0). While the avoidance (avoid.h) manoeuvres, its heading (and depth)
 * replace the guidance's, at the guidance's speed law. Yaw runs at 50 Hz, depth, roll and pitch at 25 Hz, staggered. Anti-windup: the mixer's saturation flags of each axis.
 */
#ifndef SUR_CTL_H
#define SUR_CTL_H

#include <stdbool.h>
#include <stdint.h>
#include "avoid.h"
#include "guide.h"
#include "hal.h"
#include "mix.h"
#include "nav.h"
#include "obst.h"
#include "params.h"
#include "pid.h"
#include "sense.h"

#define CTL_SPEED_TAU_S 1.0f
#define CTL_TICK_HZ 50u /* the step's rate (APP_TICK_HZ) */

enum { CTL_EV_NONE = 0, CTL_EV_REACHED = 1, CTL_EV_DONE = 2, CTL_EV_FAULT_IMU = 4, CTL_EV_FAULT_DEPTH = 8,
       CTL_EV_SKIPPED = 16, CTL_EV_AVOID = 32 };

typedef struct {
    sense_t sense;
    nav_t nav;
    nav_cfg_t nav_cfg;
    guide_cfg_t guide_cfg;   /* the guidance's parameters (sigma_h set each step) */
    guide_t guide;
    avoid_t avoid;
    avoid_cfg_t avoid_cfg;
    uint8_t avoid_div;         /* steps since the last avoidance request, mod 4 */
    bool avoid_due;            /* a step asked for an avoidance update */
    uint32_t avoid_ms;         /* the time of the last one */
    uint8_t avoid_last_state;  /* for CTL_EV_AVOID: the state changed */
    uint16_t skipped_seq;      /* the item skipped (occupied by a static obstacle) */
    uint8_t skipped_by;        /* ... by this obstacle id */
    pid_loop_t roll, pitch, yaw, depth;
    mix_t mix;
    uint16_t pulse_us[HAL_PWM_COUNT];
    float wrench[MIX_AXES];
    float out_depth, out_roll, out_pitch; /* the 25 Hz loops' last outputs */
    uint8_t phase;             /* which 25 Hz loops run this tick */
    uint8_t mode;              /* SUR_MODE */
    uint16_t seq;              /* item being swum */
    uint16_t reached_seq;      /* the last item reached (for MISSION_ITEM_REACHED) */
    float hold_x, hold_y;      /* HOLD: where */
    uint32_t last_tick_ms;
} ctl_t;

void ctl_init(ctl_t *c, const params_t *p, uint32_t now_ms);

/* Gains and settings from the parameters (after a PARAM_SET). */
void ctl_configure(ctl_t *c, const params_t *p);

/* Why a mission cannot start now (a sensor), or NULL when it can. */
const SUR_FLASH char *ctl_start_blocker(const ctl_t *c, const params_t *p, uint32_t now_ms);

/* Starts swimming item seq (the origin is the present position: the start point). */
void ctl_start(ctl_t *c, const params_t *p, const guide_item_t *item, uint16_t seq);

/* Goes on to item seq (the next one). */
void ctl_next(ctl_t *c, const guide_item_t *item, uint16_t seq);

/* Mode changes from commands. */
void ctl_set_mode(ctl_t *c, uint8_t mode);

/* One 50 Hz step; returns CTL_EV_* bits of what happened. */
uint8_t ctl_tick(ctl_t *c, const params_t *p, uint32_t now_ms, float dt_s);

/* The avoidance update with the camera's obstacle table, when a step asked for one (every
 * 4th step, 12.5 Hz, while swimming to an item): run from the main loop between steps, so
 * that its cost (tens of thousands of cycles while in conflict) stays out of the 50 Hz
 * step's budget, and in parts (the geometry, then one escape candidate a call: see
 * avoid_begin), so that no call delays the next step by much; the steps apply its commands. Returns CTL_EV_* bits: CTL_EV_SKIPPED with
 * CTL_EV_DONE when the item is occupied by a static obstacle (the app goes on to the next
 * one without MISSION_ITEM_REACHED), CTL_EV_AVOID when the avoidance state changed. */
uint8_t ctl_avoid(ctl_t *c, const obst_table_t *obst, uint32_t now_ms);

#endif /* SUR_CTL_H */
