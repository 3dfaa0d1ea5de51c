/*
 * avoid.h - velocity-obstacle avoidance with the paper's "time of obstacle avoiding"
 * (section 3; DESIGN.md "The method, where the paper is unclear"), in the horizontal plane of
 * W, for every obstacle of the camera's table (obst.h).
 *
 * Geometry, per obstacle (its position extrapolated to now with its velocity):
 *   p   = obstacle centre - robot centre (horizontal), P = |p|
 *   R_a = R_B + R_O + R_T + sigma_pos           (the expanded zone; R_T = AVOID_MARGIN_M)
 *   V_R = V - V_O                                 (a robot velocity V against the obstacle's)
 *   conflict (the relative-velocity RAY enters the zone, eqs 1-3, no trigonometry):
 *       p.V_R > 0  and  (p.V_R)^2 > |V_R|^2 (P^2 - R_a^2)
 *   the uncertain velocity inflates the cone by a disc of radius r_v = AVOID_KSIG * sigma_vel
 *   in velocity space (a Minkowski sum): V_R conflicts when its distance to the nominal cone
 *   is at most r_v (one square root).
 *   An obstacle whose vertical extent, grown by R_B + R_T, reaches neither the robot's depth
 *   nor the target's is not in the way (the depth sensor's z and the target's against the
 *   table's z and half height: a depth change lasts until the obstacle is passed).
 * Escape headings: the two velocities of the robot's speed whose relative velocity lies on
 * the inflated cone's left / right boundary (a line-circle intersection); their headings
 * (one atan2 each) and the turn times t_L, t_R (eq 7-9): the time a turn with the robot's
 * rate limit AVOID_W_MAX and angular acceleration AVOID_A_MAX, from its present heading and
 * rate, takes to reach the heading (closed form: accelerate, then turn at the limit).
 * Zones and timing (the desired velocity: the guidance's line of sight at its speed, which
 * slows near the target; a robot holding a point has no conflict with a static obstacle):
 *   safe        no conflict, or the zone further than AVOID_HORIZON_S away: ignored;
 *   watch       in conflict, time to the zone t_zone > AVOID_K * max(t_L, t_R): not yet;
 *   avoid       conventional zone, t_zone <= AVOID_K * max(t_L, t_R) (AVOID_MODE 1), or any
 *               conflict (AVOID_MODE 2, immediate): steer to the chosen boundary heading;
 *   emergency   t_zone <= the turn time of the side taken, or inside the zone: the same, at
 *               once, at half speed.
 * Side: the boundary nearer the desired heading, chosen when the manoeuvre starts and kept
 * (noise in the obstacle's velocity cannot flip it) until it ends, unless it is blocked
 * while the other is free for AVOID_FLIP_N updates in a row.
 * Several obstacles: every boundary heading of every obstacle in conflict is a candidate,
 * tested against all obstacles (the union of the cones), against the work volume ahead,
 * and where it passes its obstacle (the closest approach, on the zone's boundary: beside a
 * wall the tangent between the obstacle and the wall has no room when that point lies
 * outside the volume); the free one nearest the desired heading wins, or, when none is
 * free, the one whose worst time to a zone is the longest (the least bad).
 * End (eq 9): the desired velocity is out of every (inflated) cone, or the obstacle recedes,
 * for AVOID_HOLD_S seconds: the guidance's line of sight takes over again (the planned track
 * to the target). The inflated cone is used for the end too: ending on the nominal cone
 * would start the manoeuvre again at once.
 * Depth change (eqs 4-6), for a moving obstacle only (Fig. 9): over or under the obstacle with a vertical clearance of
 * R_B + half height + R_T inside the work volume, when that takes less time at the dive rate
 * AVOID_V_DIVE than the shorter turn and less than the time to the zone (cylinders from the
 * surface to the floor never allow it).
 * Occupied target: a static obstacle (the table's DYNAMIC flag clear: a young track's
 * velocity noise is above any fixed speed threshold) whose expanded zone
 * holds the current target, seen so for AVOID_SKIP_S from within AVOID_SKIP_RANGE_M of the
 * target: the target is skipped.
 *
 * Cost: the update runs at 12.5 Hz (every 4th step, on the odd steps that have no depth or
 * roll loop); the conflict tests cost one square root per obstacle, the headings and turn
 * times are computed only while an obstacle is in conflict.
 */
#ifndef SUR_AVOID_H
#define SUR_AVOID_H

#include <stdbool.h>
#include <stdint.h>
#include "obst.h"

#define AVOID_R_B_M 0.27f        /* the robot's collision radius (DESIGN.md) */
#define AVOID_MARGIN_M 0.10f     /* R_T, the zone's margin beyond both radii (the paper's R_T) */
#define AVOID_HOLD_S 1.0f        /* the end condition holds this long before the track is rejoined */
#define AVOID_OUT_M 0.57f        /* an obstacle this far outside the work volume is outside the pool
                                  * (its walls are at least R_B beyond it; R_B and 0.3 m of error) */
#define AVOID_INFL_MAX_M 0.40f   /* the zone's growth with sigma and age at most (else an old entry's
                                  * zone swallows the robot: an emergency metres away) */
#define AVOID_HORIZON_S 20.0f    /* beyond this time to the zone an obstacle is safe */
#define AVOID_FREE_S 10.0f       /* an escape velocity is free when no zone is nearer than this */
#define AVOID_GOAL_SLACK_S 2.0f  /* ... or than the target's time plus this: a zone beyond the target
                                  * is met on the next leg, if at all */
#define AVOID_V_DIVE 0.10f       /* m/s, the rate of a depth change */
#define AVOID_SKIP_S 1.0f        /* an occupied target is confirmed for this long */
#define AVOID_SKIP_RANGE_M 1.2f  /* ... from within this distance of it */
#define AVOID_LOOK_S 2.0f        /* a candidate velocity must keep the robot in the volume this long */
#define AVOID_EXTRAP_S 10.0f     /* an unseen obstacle moves on with its velocity this long at most */
#define AVOID_EPS_MPS 0.01f      /* a boundary velocity is aimed this far outside the cone */
#define AVOID_RV_FRAC 0.5f       /* the cone's velocity inflation (k_sigma sigma_v) at most this part of
                                  * the cruise speed: beyond the speed every velocity is in the cone */
#define AVOID_CROSS_MPS 0.03f    /* an obstacle crossing the course faster than this is passed
                                  * behind when both sides are free */
#define AVOID_STOP_S 1.5f         /* giving way, the robot is taken to stop this far along its course */
#define AVOID_MATURE_N 10u        /* a moving track of fewer reports starts no manoeuvre but an emergency */
#define AVOID_STILL_MPS 0.03f    /* ... a track slower than this is still (acted on, young or not) */
#define AVOID_SIDE_N 40u          /* a side taken on a track of fewer reports is revised (once, while
                                   * it has AVOID_MATURE_N to this many) */
#define AVOID_CROSS_SIDE_MPS 0.015f /* ... to pass behind it when it crosses faster than this */
#define AVOID_FLIP_N 3u           /* ... or it is blocked and the other free for this many updates */

enum { AVOID_MODE_NONE = 0, AVOID_MODE_TIMING = 1, AVOID_MODE_IMMEDIATE = 2 };

typedef struct {
    uint8_t mode;                /* AVOID_MODE_* */
    float k_timing;              /* AVOID_K (> 1) */
    float k_sigma;               /* AVOID_KSIG */
    float margin_m;              /* R_T: AVOID_MARGIN_M */
    float w_max, a_max;          /* AVOID_W_MAX rad/s, AVOID_A_MAX rad/s^2 */
    float hold_s;                /* AVOID_HOLD_S */
    float speed_mps;             /* CRUISE_SPD */
    float x_min, x_max, y_min, y_max, z_min, z_max; /* the work volume (of the centre) */
} avoid_cfg_t;

/* The robot now, in W. */
typedef struct {
    float x, y, z, yaw, yaw_rate;
    float des_x, des_y, des_yaw; /* the desired course (line of sight): unit vector, heading */
    float des_speed;             /* the guidance's speed on it (slower near the target) */
} avoid_robot_t;

typedef struct {
    float px, py;      /* obstacle - robot, horizontal */
    float ox, oy;      /* obstacle velocity */
    float r, rv;       /* zone radius, velocity inflation */
    float p2, h2, q;   /* |p|^2, |p|^2 - r^2, sqrt(h2) (0 inside the zone) */
    bool in_way;       /* used and at a depth that matters */
} avoid_geo_t;

enum { AVOID_STAGE_IDLE = 0, AVOID_STAGE_CANDIDATES = 1 };

/* One update's work, spread over calls (avoid_begin, then avoid_continue until it is done). */
typedef struct {
    avoid_geo_t g[OBST_MAX];
    avoid_robot_t r;
    float dt_s, prim_t, depth_des;
    float goal_s;                /* the target's time at the desired speed, plus AVOID_GOAL_SLACK_S */
    float s_yaw[2], s_t[2], s_dev[2]; /* per side of the course: best candidate */
    float tl, trr;
    float prim_z, prim_hh;
    int8_t prim;
    uint8_t conflicts, prim_id, prim_flags, prim_n;
    uint8_t stage, k, obst_k;
    bool skip;                   /* the target is occupied (confirmed) */
} avoid_work_t;

typedef struct {
    uint8_t state;               /* SUR_AVOID_STATE */
    int8_t side;                 /* +1 right (towards +yaw), -1 left, 0 none */
    uint8_t obst_id;             /* the camera's id of the obstacle decided on (0xFF none) */
    uint8_t obst_idx;            /* its table index */
    bool active;                 /* overriding the guidance (avoid, emergency, depth) */
    float t_zone, t_left, t_right, clearance_m;
    float yaw_cmd, depth_cmd;    /* the commands while active */
    float t_end_s;               /* how long the end condition has held */
    float t_occ_s;               /* how long the current target has been seen occupied */
    uint8_t occ_id;              /* the obstacle occupying it */
    uint16_t manoeuvres;         /* manoeuvres started since init */
    uint8_t flips;               /* updates in a row that wanted the other side */
    bool side_guess;             /* the side was taken on a young track (not behind one crossing faster
                                  * than the cone's inflation): revised once it is known */
    uint8_t side_id;             /* the camera's id of the obstacle the side was taken against */
    avoid_work_t w;
} avoid_t;

void avoid_init(avoid_t *a);

/* The conflict test: relative position p (obstacle minus robot), relative velocity v (robot
 * minus obstacle), zone radius r, velocity inflation rv. */
bool avoid_conflict(float px, float py, float vx, float vy, float r, float rv);

/* Time until |p - v t| = r along the relative velocity when the ray enters the zone (0
 * inside it while closing), F_INF when it misses: the update's own test (conflict_time). */
float avoid_time_to_zone(float px, float py, float vx, float vy, float r);

/* The robot velocity of speed s whose relative velocity lies on the side's boundary of the
 * cone (p, r) inflated by rv, against an obstacle moving at (ox, oy); inside the zone, out
 * sideways and away at 45 degrees. False when the speed cannot get there (the obstacle is
 * too fast on that side). */
bool avoid_boundary_velocity(float px, float py, float r, float rv, float ox, float oy, float s, int8_t side,
                             float *vx, float *vy);

/* Time for a turn through dpsi (rad, signed) from rate w0 with rate limit w_max and
 * angular acceleration a_max (closed form of eq 7's heading theta0 + w0 t + a t^2 / 2). */
float avoid_turn_time(float dpsi, float w0, float w_max, float a_max);

/* An update in parts, to bound the time of one call: avoid_begin (the geometry of all
 * obstacles and the primary conflict), then avoid_continue (one escape candidate a call,
 * then the decision) until it returns true; a->w.skip says the target is occupied. Set
 * a->w.depth_des (the guidance's depth) before the last avoid_continue. */
void avoid_begin(avoid_t *a, const avoid_cfg_t *c, const obst_table_t *t, const avoid_robot_t *r, float tx, float ty,
                 float tz, uint32_t now_ms, float dt_s);
bool avoid_continue(avoid_t *a, const avoid_cfg_t *c);

/* One update (dt_s since the last) in one call. Returns true when the current target (tx, ty, tz) is
 * occupied by a static obstacle and was confirmed so: the caller skips it (a->occ_id says
 * by which obstacle) and calls avoid_target_changed. */
bool avoid_update(avoid_t *a, const avoid_cfg_t *c, const obst_table_t *t, const avoid_robot_t *r, float tx,
                  float ty, float tz, float depth_des, uint32_t now_ms, float dt_s);

/* A new target (or a new mission): the occupancy check starts again. */
void avoid_target_changed(avoid_t *a);

/* Ends any manoeuvre (the mission stopped). */
void avoid_reset(avoid_t *a);

#endif /* SUR_AVOID_H */
