/*
 * obst.h - the obstacle table: the camera's SUR_OBSTACLE reports (body frame, at the frame's
 * time in the autopilot's clock) turned into the world frame W with the robot's own pose at
 * that time, one entry per camera track, OBST_MAX entries, each dropped OBST_EXPIRE_MS after
 * its last report (at once when the camera says the track is lost). The camera is silent
 * when nothing (no HEARTBEAT, no report) came for OBST_SILENT_MS.
 *
 * A new camera track where an entry went quiet (the camera lost it, or it left the view and
 * came back) takes that entry over (OBST_ASSOC_M). Position (predicted with the velocity) and
 * velocity are low-passed per report (OBST_ALPHA); a camera velocity above OBST_V_MAX_MPS is
 * not believed. DYNAMIC: the camera says so and the filtered speed is above OBST_DYNAMIC_MPS
 * and 4 sigma_v. An entry the camera should see (its disc inside the fields of view from the
 * lens, with a margin) and does not report is dropped; out of view it is remembered.
 * Unseen, an entry moves on with its velocity when it moves (obst_moves: DYNAMIC, or faster
 * than twice its sigma_v) and holds where it was seen when its velocity is noise (with the
 * dead reckoning right, a static obstacle's velocity is the camera's error: moved on with
 * it for 10 s, S1's entry of Figs. 32-33 stood 0.21 m from S1).
 * Reports made while the robot turns faster than OBST_TURN_MAX_RPS are left out: the view
 * sweeps, the blobs smear and split, the camera's tracks jump; the table keeps what it had.
 *
 * The pose at the frame's time: the present estimate moved back along the robot's velocity
 * by the report's age (at most OBST_MAX_AGE_MS: an older report is dropped); the attitude
 * is the present one (it changes little in the camera's 50..100 ms latency). B -> W: the
 * heading exactly, roll and pitch to first order.
 */
#ifndef SUR_OBST_H
#define SUR_OBST_H

#include <stdbool.h>
#include <stdint.h>
#include "mav.h"
#include "nav.h"

#define OBST_MAX 4u
#define OBST_EXPIRE_MS 1000u
#define OBST_SILENT_MS 2000u
#define OBST_MAX_AGE_MS 500u
#define OBST_KEEP_MS 15000u
/* "should be in view": the obstacle's disc inside 40 deg of the 45 deg horizontal half field
 * of view and 32 deg of the 36.9 deg vertical one (QVGA 4:3), from the lens */
#define OBST_VIEW_TAN 0.839f     /* tan 40 deg */
#define OBST_VIEW_KR 1.305f      /* 1 / cos 40 deg: a disc of radius r clears the edge by r */
#define OBST_VIEW_TAN_V 0.625f   /* tan 32 deg */
#define OBST_VIEW_KV 1.179f      /* 1 / cos 32 deg */
#define OBST_LENS_X_M 0.20f      /* the lens ahead of the centre (the camera's LENS_OFFSET_B) */
#define OBST_VIEW_FAR_M 2.50f
#define OBST_ASSOC_M 0.25f        /* a new track this near a quiet entry is the same obstacle */
#define OBST_ASSOC_QUIET_MS 150u  /* ... an entry not reported for this long */
#define OBST_ALPHA 0.3f           /* position and velocity low-pass, per report */
#define OBST_SIGMA_V_SLACK 0.01f  /* m/s: a report's velocity counts when its sigma_v is at most
                                   * 1.5 times the entry's and this */
#define OBST_TURN_MAX_RPS 0.35f  /* reports taken while the robot turns slower than this */
#define OBST_GAP_S 0.5f           /* a longer gap restarts the position at the report */
#define OBST_V_MAX_MPS 0.30f      /* a new track's camera velocity above this is not believed */
#define OBST_DYNAMIC_MPS 0.04f    /* the table's DYNAMIC flag: the filtered speed above this */

typedef struct {
    float p[3], v[3];          /* W */
    float radius_m, half_height_m, sigma_pos_m, sigma_vel_mps;
    uint32_t t_ms;             /* autopilot time of its frame */
    uint8_t id, flags;
    uint8_t n;                 /* reports in the track (255: at least) */
    bool used;
    bool lost;                 /* the camera reported the track lost: kept only out of view */
} obst_t;

typedef struct {
    obst_t o[OBST_MAX];
    uint32_t last_rx_ms;       /* anything from the camera */
    bool seen;                 /* the camera has talked since boot */
    uint16_t reports, dropped; /* reports taken, and dropped (too old, table full) */
    uint16_t turning;          /* reports left out while the robot turned fast */
    uint32_t turning_ms;       /* ... the last one: until OBST_EXPIRE_MS after it nothing in view expires */
} obst_table_t;

void obst_init(obst_table_t *t);

/* A camera frame arrived (HEARTBEAT or report): the camera is alive. */
void obst_heard(obst_table_t *t, uint32_t now_ms);

/* One SUR_OBSTACLE report, with the navigation's present state. */
void obst_ingest(obst_table_t *t, const mavlink_sur_obstacle_t *r, const nav_t *n, uint32_t now_ms);

/* Drops expired entries (the navigation's pose says which are in the camera's view). */
void obst_expire(obst_table_t *t, const nav_t *n, uint32_t now_ms);

/* 1 when an unseen entry moves on with its velocity, 0 when it holds where it was seen: a
 * static one (DYNAMIC clear) whose velocity is within twice its sigma (|vx| + |vy|) is the
 * camera's noise, with the dead reckoning right (nav.h: vz in the drag) the robot's drift is
 * not in it. */
float obst_moves(const obst_t *o);

/* True when the camera talked within OBST_SILENT_MS. */
bool obst_camera_ok(const obst_table_t *t, uint32_t now_ms);

#endif /* SUR_OBST_H */
