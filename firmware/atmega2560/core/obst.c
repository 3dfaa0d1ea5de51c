/* obst.c - see obst.h. */
#include "obst.h"

#include <string.h>
#include "avoid.h"
#include "fmath.h"

void obst_init(obst_table_t *t)
{
    memset(t, 0, sizeof *t);
}

void obst_heard(obst_table_t *t, uint32_t now_ms)
{
    t->last_rx_ms = now_ms;
    t->seen = true;
}

bool obst_camera_ok(const obst_table_t *t, uint32_t now_ms)
{
    return t->seen && (uint32_t)(now_ms - t->last_rx_ms) <= OBST_SILENT_MS;
}

float obst_moves(const obst_t *o)
{
    bool moves = (o->flags & SUR_OBSTACLE_FLAGS_DYNAMIC) || f_abs(o->v[0]) + f_abs(o->v[1]) > 2.0f * o->sigma_vel_mps;
    return moves ? 1.0f : 0.0f; /* a factor of the time: no branch at the three callers */
}

/* Body vector to W: yaw exactly, roll and pitch to first order. */
static void to_world(const nav_t *n, const float b[3], float w[3])
{
    float s, c;
    f_sincos(n->yaw, &s, &c);
    float th = n->pitch, ph = n->roll;
    /* R = Rz(yaw) Ry(pitch) Rx(roll), small pitch and roll */
    float x = b[0] + th * b[2], y = b[1] - ph * b[2], z = -th * b[0] + ph * b[1] + b[2];
    w[0] = c * x - s * y;
    w[1] = s * x + c * y;
    w[2] = z;
}

void obst_ingest(obst_table_t *t, const mavlink_sur_obstacle_t *r, const nav_t *n, uint32_t now_ms)
{
    obst_heard(t, now_ms);
    uint32_t age = now_ms - r->time_boot_ms;
    const float pb[3] = {r->x, r->y, r->z}, vb[3] = {r->vx, r->vy, r->vz};
    bool finite = true;
    for (uint8_t k = 0; k < 3u; k++) {
        finite = finite && f_isfinite(pb[k]) && f_isfinite(vb[k]);
    }
    if (age > OBST_MAX_AGE_MS || !finite || !f_isfinite(r->radius) || !(r->radius >= 0.0f)) {
        t->dropped++;
        return;
    }
    if (f_abs(n->rate[2]) > OBST_TURN_MAX_RPS) {
        t->turning++; /* the camera's view sweeps: its blobs smear and split, its tracks jump */
        t->turning_ms = now_ms;
        return;
    }
    float dt = (float)age * 0.001f;
    float pw[3], vw[3];
    to_world(n, pb, pw);
    to_world(n, vb, vw);
    const float robot[3] = {n->x - n->vx * dt, n->y - n->vy * dt, n->z - n->vz * dt};
    for (uint8_t k = 0; k < 3u; k++) {
        pw[k] += robot[k];
    }
    obst_t *slot = NULL, *free_slot = NULL, *oldest = NULL, *near = NULL;
    float near_d2 = F_INF;
    for (uint8_t i = 0; i < OBST_MAX; i++) {
        obst_t *o = &t->o[i];
        if (o->used && o->id == r->id) {
            slot = o;
        } else if (!o->used && free_slot == NULL) {
            free_slot = o;
        } else if (o->used && (oldest == NULL || (int32_t)(o->t_ms - oldest->t_ms) < 0)) {
            oldest = o;
        }
        /* the same obstacle under another track id: an entry the camera no longer reports
         * (lost, or out of view) where this report is, or one reported now whose centre is
         * within the larger radius of this one's (solids do not overlap: the camera split a
         * blob into two tracks) */
        if (o->used && o->id != r->id) {
            uint32_t quiet = r->time_boot_ms - o->t_ms;
            float ta = (float)quiet * 0.001f * obst_moves(o);
            if (ta > AVOID_EXTRAP_S) {
                ta = AVOID_EXTRAP_S;
            }
            float ex = o->p[0] + o->v[0] * ta - pw[0], ey = o->p[1] + o->v[1] * ta - pw[1];
            float gate = quiet > OBST_ASSOC_QUIET_MS ? o->radius_m + r->radius + OBST_ASSOC_M
                                                     : (o->radius_m > r->radius ? o->radius_m : r->radius);
            float d2 = ex * ex + ey * ey;
            if (d2 < gate * gate && d2 < near_d2) {
                near = o;
                near_d2 = d2;
            }
        }
    }
    if (r->flags & SUR_OBSTACLE_FLAGS_LOST) {
        if (slot != NULL) {
            slot->lost = true; /* obst_expire decides: in view it goes, out of view it stays */
        }
        return;
    }
    bool fresh = false;
    if (slot == NULL && near != NULL) {
        slot = near; /* re-acquired */
    } else if (slot == NULL) {
        slot = free_slot != NULL ? free_slot : oldest; /* full: the stalest track gives way */
        if (free_slot == NULL) {
            t->dropped++;
        }
        fresh = true;
    }
    /* Position and velocity over the water, low-passed per report (OBST_ALPHA): the W
     * position with the robot's pose at the frame's time, the camera's velocity (its own
     * motion removed; reports taken while the robot turns fast are left out above); a new
     * track starts at the report, with the camera's velocity when it is plausible. */
    float ft = fresh ? 0.0f : (float)(uint32_t)(r->time_boot_ms - slot->t_ms) * 0.001f;
    uint8_t dyn_flag = r->flags & SUR_OBSTACLE_FLAGS_DYNAMIC; /* the camera's say, or (below) the entry's */
    bool plausible = vw[0] * vw[0] + vw[1] * vw[1] < OBST_V_MAX_MPS * OBST_V_MAX_MPS;
    if (fresh || ft >= OBST_GAP_S) {
        for (uint8_t k = 0; k < 3u; k++) {
            slot->p[k] = pw[k];
            if (fresh) {
                slot->v[k] = plausible && k < 2u ? vw[k] : 0.0f;
            }
        }
    } else {
        for (uint8_t k = 0; k < 3u; k++) {
            float pred = slot->p[k] + slot->v[k] * ft;
            slot->p[k] = pred + OBST_ALPHA * (pw[k] - pred);
        }
        /* the velocity only from a track that knows it as well as the entry does: a new
         * camera track of the same obstacle starts from rest (its sigma_v 0.1-0.3 m/s), and
         * taking its first velocities over made a crossing D1 of Figs. 32-33 "static" while
         * the robot passed behind it, and it turned back ahead of it */
        if (plausible && r->sigma_vel <= 1.5f * slot->sigma_vel_mps + OBST_SIGMA_V_SLACK) {
            for (uint8_t k = 0; k < 2u; k++) {
                slot->v[k] += OBST_ALPHA * (vw[k] - slot->v[k]);
            }
            slot->sigma_vel_mps = r->sigma_vel;
        } else {
            dyn_flag = slot->flags & SUR_OBSTACLE_FLAGS_DYNAMIC; /* nor its flag */
        }
        slot->v[2] = 0.0f;
    }
    if (fresh) {
        slot->sigma_vel_mps = r->sigma_vel;
    }
    slot->radius_m = r->radius;
    slot->half_height_m = r->half_height;
    /* the camera's sigma alone: a report is relative to the robot and turned into W with the
     * robot's estimated pose, so the dead reckoning's error moves robot and obstacle alike
     * (what drifts after the report is the zone's growth with age, avoid.c) */
    slot->sigma_pos_m = r->sigma_pos;
    slot->t_ms = r->time_boot_ms;
    slot->id = r->id;
    slot->n = fresh ? 1u : (uint8_t)(slot->n + (slot->n < 255u));
    float sp2 = slot->v[0] * slot->v[0] + slot->v[1] * slot->v[1];
    /* DYNAMIC: the camera says so (its speed against its velocity's sigma) and the filtered
     * speed is above OBST_DYNAMIC_MPS and 4 sigma_v; a young track's noisy first velocity is
     * not enough, nor the camera's velocity error, which lasts seconds (a static obstacle seen
     * "moving" at 0.05 m/s with sigma 0.02 took a depth change and was extrapolated past the
     * robot while out of view below it) */
    bool dyn = sp2 > OBST_DYNAMIC_MPS * OBST_DYNAMIC_MPS && sp2 > 16.0f * slot->sigma_vel_mps * slot->sigma_vel_mps;
    /* a new camera track of a moving obstacle is not DYNAMIC for its first reports: taken
     * over, the entry keeps its flag until the track's velocity counts (above), while its
     * filtered speed says so */
    slot->flags = (uint8_t)(((r->flags & (uint8_t)~SUR_OBSTACLE_FLAGS_DYNAMIC) | dyn_flag)
                            & (dyn ? 0xFFu : (uint8_t)~SUR_OBSTACLE_FLAGS_DYNAMIC));
    slot->used = true;
    slot->lost = false;
    t->reports++;
}

/* True when the camera would see the obstacle (radius r) at W position p from pose n: a disc
 * of its radius round its centre inside the horizontal and vertical fields of view from the
 * lens, with a margin (the camera drops blobs that touch the frame's border; the disc also
 * keeps out what is too near to fit), and nearer than OBST_VIEW_FAR_M ahead. An obstacle
 * well above or below the robot is out of view (it was forgotten at once after a depth
 * change, and the robot came back down on it). Level: the pitch is small beside the margin. */
static bool in_view(const nav_t *n, const float p[3], float r)
{
    float s, c;
    f_sincos(n->yaw, &s, &c);
    float dx = p[0] - n->x, dy = p[1] - n->y;
    float bx = c * dx + s * dy - OBST_LENS_X_M, by = c * dy - s * dx; /* from the lens, body x, y */
    return f_abs(by) + OBST_VIEW_KR * r < OBST_VIEW_TAN * bx
        && f_abs(p[2] - n->z) + OBST_VIEW_KV * r < OBST_VIEW_TAN_V * bx && bx < OBST_VIEW_FAR_M;
}

void obst_expire(obst_table_t *t, const nav_t *n, uint32_t now_ms)
{
    for (uint8_t i = 0; i < OBST_MAX; i++) {
        obst_t *o = &t->o[i];
        if (!o->used) {
            continue;
        }
        uint32_t age = now_ms - o->t_ms;
        if (age > OBST_KEEP_MS) {
            o->used = false;
            continue;
        }
        if ((age <= OBST_EXPIRE_MS && !o->lost) || (uint32_t)(now_ms - t->turning_ms) <= OBST_EXPIRE_MS) {
            continue; /* fresh, or its reports were left out while the robot turned */
        }
        float dt = (float)age * 0.001f * obst_moves(o);
        const float p[3] = {o->p[0] + o->v[0] * dt, o->p[1] + o->v[1] * dt, o->p[2]};
        if (in_view(n, p, o->radius_m)) {
            o->used = false; /* the camera would see it if it were there */
        }
    }
}
