/*
 * guide.h - waypoint guidance: line of sight to the current item, its depth, its hold time
 * and self-rotation in place, then the next item; after the last one the mission is done
 * (the app then stops the thrusters and the robot surfaces on its buoyancy).
 *
 * Items (mstore.h): MAV_CMD_NAV_WAYPOINT (param1 hold s, param2 acceptance radius m, 0: the
 * WP_RADIUS parameter) and MAV_CMD_NAV_LOITER_TURNS with radius 0 (param1 turns: swim to the
 * point, then turn in place that many times, clockwise seen from above, at GUIDE_ROT_RATE).
 * Reached: the 3D distance from the estimate to the item within the acceptance radius less
 * the estimate's horizontal sigma (so that the robot itself, not only its estimate, is in
 * the circle), but never less than GUIDE_ACC_MIN of the radius; or, halfway between that
 * and the radius, when the distance has grown for GUIDE_PASS_TICKS steps (the closest
 * approach has passed: going on would only circle the point), once GUIDE_PASS_MIN_S has gone
 * by (a robot at rest next to the point bobs closer and away).
 * Line of sight: heading atan2(dy, dx); surge speed CRUISE_SPD, slowed within GUIDE_SLOW_R of
 * the point (v = CRUISE_SPD * d / GUIDE_SLOW_R, at least GUIDE_V_MIN), full while the
 * heading error is within GUIDE_TURN_ERR and falling to 0 at twice it (the robot turns
 * first, then swims). Depth: the item's z.
 */
#ifndef SUR_GUIDE_H
#define SUR_GUIDE_H

#include <stdbool.h>
#include <stdint.h>

#define GUIDE_PASS_TICKS 10u
#define GUIDE_PASS_MIN_S 1.0f /* the passing rule only after this long swimming to the item */

typedef enum {
    GUIDE_GOTO = 0, /* swimming to the item */
    GUIDE_HOLD,     /* at the item, holding for its time */
    GUIDE_ROTATE,   /* at the item, turning in place */
    GUIDE_DONE,     /* past the last item */
} guide_phase_t;

typedef struct {
    float x, y, z;     /* W, m */
    float accept_m;    /* resolved radius */
    float hold_s;
    float turns;       /* > 0: a self-rotation item */
} guide_item_t;

typedef struct {
    float cruise_mps, slow_r_m, v_min_mps, rot_rate_rps, turn_err_rad;
    float acc_min;     /* GUIDE_ACC_MIN: the smallest fraction of a radius asked for */
    float sigma_h_m;   /* the navigation's horizontal sigma now */
} guide_cfg_t;

typedef struct {
    guide_phase_t phase;
    guide_item_t item;
    float t_phase_s;     /* time in the present phase */
    float yaw_hold;      /* heading kept while holding */
    float turned_rad;    /* accumulated rotation */
    /* setpoints */
    float yaw_sp, surge_sp, depth_sp, yaw_rate_ff;
    float los_yaw;       /* the line of sight's heading (what the avoidance calls desired) */
    float los_speed;     /* ... and the speed on it before the turn-first factor */
    float dist_m;        /* 3D distance to the item */
    float best_m;        /* the closest the estimate came to it */
    uint8_t receding;    /* steps the distance has grown inside the radius */
} guide_t;

/* The turn-first factor of the speed for a heading error: 1 within turn_err, 0 beyond twice
 * it, linear between. */
float guide_turn_factor(float err, float turn_err);

/* Begins swimming to item (phase GOTO). */
void guide_start(guide_t *g, const guide_item_t *item, float yaw_now);

/* One step with the estimate (x, y, z, yaw). Returns true once when the item was reached
 * (GOTO -> HOLD / ROTATE) and sets *finished when the item's hold / rotation is over (the
 * app then starts the next item or ends the mission). */
bool guide_update(guide_t *g, const guide_cfg_t *c, float x, float y, float z, float yaw, float dt_s, bool *finished);

#endif /* SUR_GUIDE_H */
