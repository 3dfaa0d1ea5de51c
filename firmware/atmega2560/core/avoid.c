/* avoid.c - see avoid.h. */
#include "avoid.h"
#include "mav.h"
#include "pid.h"

#include <math.h>
#include <string.h>
#include "fmath.h"

/* ------------------------------------------------------------------ pure geometry */

F_NOINLINE bool avoid_boundary_velocity(float px, float py, float r, float rv, float ox, float oy, float s, int8_t side,
                             float *vx, float *vy)
{
    float p2 = px * px + py * py;
    float inv_p = p2 > 1e-12f ? 1.0f / sqrtf(p2) : 0.0f;
    float sg = (float)side;
    if (p2 <= r * r) {
        /* inside the zone the cone has opened to a half plane: out sideways on the side asked
         * for and away from the obstacle, at 45 degrees to both */
        *vx = s * 0.70710678f * (-sg * py - px) * inv_p;
        *vy = s * 0.70710678f * (sg * px - py) * inv_p;
        return true;
    }
    float ca = sqrtf(p2 - r * r) * inv_p, sa = r * inv_p; /* cos, sin of the half angle */
    float ux = px * inv_p, uy = py * inv_p;
    /* boundary direction b: p's direction turned by side * a; its outward normal n: b turned
     * by side * 90 degrees */
    float bx = ux * ca - sg * uy * sa, by = sg * ux * sa + uy * ca;
    float nx = -sg * by, ny = sg * bx;
    /* V = V_O + d n + t b with d = rv + eps, |V| = s: t^2 + 2 (w.b) t + |w|^2 - s^2 = 0 */
    float d = rv + AVOID_EPS_MPS;
    float wx = ox + d * nx, wy = oy + d * ny;
    float wb = wx * bx + wy * by;
    float disc = wb * wb - (wx * wx + wy * wy) + s * s;
    if (disc < 0.0f) {
        return false;
    }
    float t = -wb + sqrtf(disc);
    if (t < 0.0f) {
        return false; /* only a velocity that moves away from the obstacle has this speed */
    }
    *vx = wx + t * bx;
    *vy = wy + t * by;
    return true;
}

F_NOINLINE float avoid_turn_time(float dpsi, float w0, float w_max, float a_max)
{
    float th = f_abs(dpsi);
    if (th <= 0.0f) {
        return 0.0f;
    }
    float w = dpsi > 0.0f ? w0 : -w0; /* the rate towards the turn */
    if (w >= w_max) {
        return th / w;
    }
    float t1 = (w_max - w) / a_max;
    float th1 = w * t1 + 0.5f * a_max * t1 * t1;
    if (th1 >= th) {
        return (-w + sqrtf(w * w + 2.0f * a_max * th)) / a_max;
    }
    return t1 + (th - th1) / w_max;
}

/* ------------------------------------------------------------------ the update */

/* The conflict test on prepared geometry (no square root), and, when it is one, the time to
 * the zone (one square root, one division); F_INF when none. */
F_NOINLINE static float conflict_time(const avoid_geo_t *g, float vx, float vy)
{
    float rx = vx - g->ox, ry = vy - g->oy;
    float pv = g->px * rx + g->py * ry;
    if (g->h2 <= 0.0f) {
        return pv > 0.0f ? 0.0f : F_INF;
    }
    if (pv <= 0.0f && g->rv <= 0.0f) {
        return F_INF; /* the common case: moving away from it */
    }
    float v2 = rx * rx + ry * ry;
    float disc = pv * pv - v2 * g->h2;
    bool hit = pv > 0.0f && disc > 0.0f;
    if (!hit) {
        if (g->rv <= 0.0f) {
            return F_INF;
        }
        float cr = f_abs(g->px * ry - g->py * rx);
        hit = (pv * g->q + cr * g->r >= 0.0f) ? (cr * g->q - pv * g->r <= g->rv * g->p2) : (v2 <= g->rv * g->rv);
        if (!hit) {
            return F_INF;
        }
    }
    if (pv <= 0.0f || v2 <= 1e-12f) {
        return 0.0f; /* inflated only, and not closing: the zone is as near as it gets now */
    }
    return (pv - (disc > 0.0f ? sqrtf(disc) : 0.0f)) / v2;
}

/* The geometry of one obstacle for conflict_time. */
static void prepare(avoid_geo_t *g)
{
    g->p2 = g->px * g->px + g->py * g->py;
    g->h2 = g->p2 - g->r * g->r;
    g->q = g->h2 > 0.0f ? sqrtf(g->h2) : 0.0f;
    g->in_way = true;
}

bool avoid_conflict(float px, float py, float vx, float vy, float r, float rv)
{
    avoid_geo_t g = {.px = px, .py = py, .r = r, .rv = rv};
    prepare(&g);
    return conflict_time(&g, vx, vy) < F_INF;
}

float avoid_time_to_zone(float px, float py, float vx, float vy, float r)
{
    avoid_geo_t g = {.px = px, .py = py, .r = r};
    prepare(&g);
    return conflict_time(&g, vx, vy);
}

/* The worst (shortest) time to a zone of velocity (vx, vy) over the obstacles in the way,
 * AVOID_HORIZON_S when none is in conflict within AVOID_FREE_S and before the target's time
 * (w->goal_s); -1 when it leaves the work volume. */
F_NOINLINE static float worst_time(const avoid_work_t *w, const avoid_cfg_t *c, float vx, float vy)
{
    const avoid_geo_t *g = w->g;
    const avoid_robot_t *r = &w->r;
    float nx = r->x + vx * AVOID_LOOK_S, ny = r->y + vy * AVOID_LOOK_S;
    if ((nx < c->x_min && vx < 0.0f) || (nx > c->x_max && vx > 0.0f) || (ny < c->y_min && vy < 0.0f)
        || (ny > c->y_max && vy > 0.0f)) {
        return -1.0f;
    }
    float worst = AVOID_HORIZON_S;
    for (uint8_t i = 0; i < OBST_MAX; i++) {
        if (g[i].in_way) {
            float tz = conflict_time(&g[i], vx, vy);
            if (tz < worst) {
                worst = tz;
            }
        }
    }
    /* a conflict further off than AVOID_FREE_S is met when it comes: with the horizon alone
     * a cluttered pool left no side free (S1 7 s off made passing behind D1 "not free") */
    return worst < AVOID_FREE_S && worst < w->goal_s ? worst : AVOID_HORIZON_S;
}

void avoid_init(avoid_t *a)
{
    memset(a, 0, sizeof *a);
    a->obst_id = 0xFFu;
    a->t_zone = a->t_left = a->t_right = F_INF;
    a->clearance_m = F_INF;
}

void avoid_reset(avoid_t *a)
{
    uint16_t n = a->manoeuvres;
    avoid_init(a);
    a->manoeuvres = n;
}

void avoid_target_changed(avoid_t *a)
{
    a->t_occ_s = 0.0f;
}

static void end_manoeuvre(avoid_t *a)
{
    a->active = false;
    a->side = 0;
    a->state = SUR_AVOID_STATE_CLEAR;
    a->t_end_s = 0.0f;
}

/* The first part of an update: the geometry of every obstacle, the primary conflict, the
 * occupied target; the update ends here when nothing is in conflict. */
void avoid_begin(avoid_t *a, const avoid_cfg_t *c, const obst_table_t *t, const avoid_robot_t *r, float tx, float ty,
                 float tz, uint32_t now_ms, float dt_s)
{
    avoid_work_t *w = &a->w;
    w->stage = AVOID_STAGE_IDLE;
    w->skip = false;
    if (c->mode == AVOID_MODE_NONE) {
        end_manoeuvre(a);
        a->t_occ_s = 0.0f;
        return;
    }
    w->r = *r;
    w->dt_s = dt_s;
    /* a conflict that would begin after the robot reached its target is no conflict of
     * this leg (Figs. 32-33: S2's entry 1.3 m beyond target G, 0.5 m off, closed the side
     * that led round S1 to G, and the robot fled the other way for minutes) */
    float gx = tx - r->x, gy = ty - r->y, g2 = gx * gx + gy * gy;
    w->goal_s = r->des_speed > 0.01f ? sqrtf(g2) / r->des_speed + AVOID_GOAL_SLACK_S : AVOID_HORIZON_S;
    avoid_geo_t *g = w->g;
    const float dvx = r->des_speed * r->des_x, dvy = r->des_speed * r->des_y; /* the desired velocity */
    int8_t prim = -1;
    uint8_t conflicts = 0;
    float prim_t = AVOID_HORIZON_S, near_p2 = F_INF, near_r = 0.0f;
    bool occupied = false;
    uint8_t occ_id = 0xFFu;
    for (uint8_t i = 0; i < OBST_MAX; i++) {
        const obst_t *o = &t->o[i];
        g[i].in_way = false;
        if (!o->used) {
            continue;
        }
        /* the time since its report moves an obstacle on with its filtered velocity when
         * obst_moves says it moves (DYNAMIC, or a slow one flagged static whose velocity is
         * over twice its sigma: it must not be left behind), and swells a moving one's zone,
         * capped; a static one (the table's DYNAMIC flag clear) keeps the size it was seen
         * with, and one whose velocity is noise stays where it was seen */
        float age = (float)(uint32_t)(now_ms - o->t_ms) * 0.001f;
        if (age > OBST_KEEP_MS * 0.001f) {
            age = OBST_KEEP_MS * 0.001f;
        }
        float ea = (age < AVOID_EXTRAP_S ? age : AVOID_EXTRAP_S) * obst_moves(o); /* beyond: the zone grows */
        if (!(o->flags & SUR_OBSTACLE_FLAGS_DYNAMIC)) {
            age = 0.0f;
        }
        float ox = o->p[0] + o->v[0] * ea, oy = o->p[1] + o->v[1] * ea;
        if (ox < c->x_min - AVOID_OUT_M || ox > c->x_max + AVOID_OUT_M || oy < c->y_min - AVOID_OUT_M
            || oy > c->y_max + AVOID_OUT_M) {
            continue; /* outside the pool: the camera's error (a track born while the view swept) */
        }
        float gap = AVOID_R_B_M + o->half_height_m + c->margin_m;
        float zr = c->margin_m + AVOID_R_B_M + o->radius_m;
        /* a static obstacle on the current target: the robot cannot get there without touching
         * (where it was seen: moved on with 0.021 m/s of camera noise for 10 s, S1 of Figs.
         * 32-33 "occupied" a target 0.63 m from it and the demo skipped two) */
        if (!(o->flags & SUR_OBSTACLE_FLAGS_DYNAMIC)) {
            float ex = tx - o->p[0], ey = ty - o->p[1], zo = AVOID_R_B_M + o->radius_m;
            /* checked from near (g2): the camera sees it well */
            if (ex * ex + ey * ey < zo * zo && f_abs(tz - o->p[2]) < gap - c->margin_m
                && g2 < AVOID_SKIP_RANGE_M * AVOID_SKIP_RANGE_M) {
                occupied = true;
                occ_id = o->id;
            }
        }
        if (f_abs(r->z - o->p[2]) >= gap && f_abs(tz - o->p[2]) >= gap) {
            continue; /* over or under it, now and at the target's depth (a depth change ends
                       * when the obstacle is passed, not when the robot is over it) */
        }
        avoid_geo_t *gi = &g[i];
        float infl = o->sigma_pos_m + o->sigma_vel_mps * age;
        if (infl > AVOID_INFL_MAX_M) {
            infl = AVOID_INFL_MAX_M;
        }
        /* the velocity's inflation, capped: at or beyond the robot's speed no boundary velocity
         * exists and every velocity, fleeing too, is in the cone (the robot then fled from
         * young tracks, sigma_v up to 0.12 m/s, into the work volume's corners and stayed) */
        float rv = c->k_sigma * o->sigma_vel_mps, rv_max = AVOID_RV_FRAC * c->speed_mps;
        *gi = (avoid_geo_t){.px = ox - r->x, .py = oy - r->y, .ox = o->v[0], .oy = o->v[1], .r = zr + infl,
                      .rv = rv < rv_max ? rv : rv_max};
        prepare(gi);
        if (gi->p2 < near_p2) {
            near_p2 = gi->p2;
            near_r = o->radius_m;
        }
        float tzone = conflict_time(gi, dvx, dvy);
        if (tzone < AVOID_HORIZON_S && tzone < w->goal_s) {
            conflicts |= (uint8_t)(1u << i);
            if (tzone < prim_t) {
                prim_t = tzone;
                prim = (int8_t)i;
            }
        }
    }
    a->clearance_m = near_p2 < F_INF ? sqrtf(near_p2) - near_r - AVOID_R_B_M : F_INF;
    a->t_zone = prim >= 0 ? prim_t : F_INF;

    /* the occupied target, confirmed for AVOID_SKIP_S */
    if (occupied) {
        a->t_occ_s += dt_s;
        if (a->t_occ_s >= AVOID_SKIP_S) {
            a->occ_id = occ_id;
            a->t_occ_s = 0.0f;
            w->skip = true;
        }
    } else {
        a->t_occ_s = 0.0f;
    }

    if (prim < 0) {
        a->t_left = a->t_right = F_INF;
        if (a->active) {
            a->t_end_s += dt_s; /* eq 9: the desired velocity is out of every cone */
            if (a->t_end_s >= c->hold_s) {
                end_manoeuvre(a);
            }
        } else {
            a->state = SUR_AVOID_STATE_CLEAR;
            a->obst_id = 0xFFu;
        }
        return;
    }
    const avoid_geo_t *pg = &g[prim];
    /* the obstacle recedes: on the desired course the gap opens (the inflation alone keeps
     * the conflict) */
    if (a->active) {
        float rx = dvx - pg->ox, ry = dvy - pg->oy;
        if (pg->px * rx + pg->py * ry < 0.0f && pg->h2 > 0.0f) {
            a->t_end_s += dt_s;
            if (a->t_end_s >= c->hold_s) {
                end_manoeuvre(a);
                return;
            }
        } else {
            a->t_end_s = 0.0f;
        }
    } else {
        a->t_end_s = 0.0f;
    }
    const obst_t *o = &t->o[prim];
    w->prim = prim;
    w->prim_t = prim_t;
    w->conflicts = conflicts;
    w->prim_id = o->id;
    w->prim_flags = o->flags;
    w->prim_n = o->n;
    w->prim_z = o->p[2];
    w->prim_hh = o->half_height_m;
    w->s_t[0] = w->s_t[1] = -2.0f;
    w->s_dev[0] = w->s_dev[1] = F_INF;
    w->tl = w->trr = F_INF;
    w->k = 0;
    w->obst_k = (uint8_t)prim;
    w->stage = AVOID_STAGE_CANDIDATES;
}

/* One escape candidate: side sd of obstacle i (the primary's give t_L, t_R). */
static void candidate(avoid_work_t *w, const avoid_cfg_t *c, uint8_t i, int8_t sd, bool primary)
{
    const avoid_geo_t *gi = &w->g[i];
    float vx, vy;
    if (!avoid_boundary_velocity(gi->px, gi->py, gi->r, gi->rv, gi->ox, gi->oy, c->speed_mps, sd, &vx, &vy)) {
        return;
    }
    float yaw = f_atan2(vy, vx);
    if (primary) {
        float tt = avoid_turn_time(pid_wrap_pi(yaw - w->r.yaw), w->r.yaw_rate, c->w_max, c->a_max);
        if (sd < 0) {
            w->tl = tt;
        } else {
            w->trr = tt;
        }
    }
    float wt = worst_time(w, c, vx, vy);
    /* where the robot passes the obstacle (the closest approach of the relative motion, on
     * the zone's boundary) must be in the work volume: beside a wall, a tangent that leads
     * between the obstacle and the wall has no room there (Figs. 32-33: S1 and S2 stand
     * 0.27-0.33 m from the y_max side of the volume, their zones 0.5 m; the robot took the
     * gap, nearer its course, and touched them: contacts 33 -> 15 over seeds 1-32 on the
     * native build; on the AVR image, seeds 1-16, 18 -> 19: docs/avoidance.md) */
    float rx = vx - gi->ox, ry = vy - gi->oy;
    float v2 = rx * rx + ry * ry;
    if (wt > 0.0f && v2 > 1e-6f) {
        float ts = (gi->px * rx + gi->py * ry) / v2;
        float ax = w->r.x + vx * ts, ay = w->r.y + vy * ts;
        if (ts > 0.0f && (ax < c->x_min || ax > c->x_max || ay < c->y_min || ay > c->y_max)) {
            wt = -1.0f;
        }
    }
    float dv = pid_wrap_pi(yaw - w->r.des_yaw);
    float dev = f_abs(dv);
    uint8_t j = dv >= 0.0f ? 1u : 0u;
    bool free_ = wt >= AVOID_HORIZON_S, was_free = w->s_t[j] >= AVOID_HORIZON_S;
    if ((free_ && (!was_free || dev < w->s_dev[j])) || (!free_ && !was_free && wt > w->s_t[j])) {
        w->s_yaw[j] = yaw;
        w->s_t[j] = wt;
        w->s_dev[j] = dev;
    }
}

/* True when the robot, stopping on its course (AVOID_STOP_S of its desired velocity on),
 * is in no obstacle's nominal cone: every obstacle in the way passes it by. (Inflated, every
 * cone holds the still robot: an obstacle's velocity off by rv would reach it some day.) */
static bool stop_free(const avoid_work_t *w)
{
    float sx = w->r.des_speed * AVOID_STOP_S * w->r.des_x, sy = w->r.des_speed * AVOID_STOP_S * w->r.des_y;
    for (uint8_t i = 0; i < OBST_MAX; i++) {
        if (w->g[i].in_way) {
            avoid_geo_t g = w->g[i];
            g.px -= sx;
            g.py -= sy;
            g.rv = 0.0f;
            prepare(&g);
            if (conflict_time(&g, 0.0f, 0.0f) < AVOID_FREE_S) {
                return false;
            }
        }
    }
    return true;
}

/* The decision, once the candidates are in. */
static void decide(avoid_t *a, const avoid_cfg_t *c)
{
    avoid_work_t *w = &a->w;
    const avoid_geo_t *pg = &w->g[w->prim];
    const float *s_t = w->s_t, *s_dev = w->s_dev;
    bool f0 = s_t[0] >= AVOID_HORIZON_S, f1 = s_t[1] >= AVOID_HORIZON_S;
    /* across the course: the side behind it (where it comes from) */
    float cr = w->r.des_x * pg->oy - w->r.des_y * pg->ox;
    bool crossing = f_abs(cr) > AVOID_CROSS_MPS;
    int8_t behind = cr > 0.0f ? -1 : 1;
    int8_t want; /* the side this update alone would take */
    if (f0 != f1) {
        want = f1 ? 1 : -1;
    } else if (f0) {
        /* both free: behind an obstacle that crosses the course (it stays in the camera's
         * view; ahead of it the robot turns its back on it and rejoins the track, blind,
         * across its path), else the side nearer the desired heading */
        want = crossing ? behind : (s_dev[1] < s_dev[0] ? 1 : -1);
    } else if (s_t[0] > -2.0f || s_t[1] > -2.0f) {
        want = s_t[1] > s_t[0] ? 1 : -1; /* the least bad */
    } else {
        want = 0; /* no boundary reachable at this speed */
    }
    /* a side taken on a young track's first guess of its velocity is revised once, when the
     * track is known: behind an obstacle that crosses the course while both sides are free
     * (a slow crossing one, its velocity under twice its sigma, was passed ahead of, lost
     * from view and met on the way back to the track; docs/avoidance.md). Not in an
     * emergency: there is no time for second thoughts. Only on the track the side was taken
     * against: a re-tracked obstacle's young track is the camera's first guess again (S1's
     * noise revised its side in Figs. 32-33, a head-on one's at sigma_v 0.05). Spent only on
     * a change: a young track that first said the side taken was behind it had the revision
     * used up on that, and at sigma_v 0.05 its next reports said the other way */
    bool revise = a->state == SUR_AVOID_STATE_AVOID && a->side_guess && a->side_id == w->prim_id
                  && w->prim_n >= AVOID_MATURE_N && w->prim_n < AVOID_SIDE_N && f0 && f1
                  && f_abs(cr) > AVOID_CROSS_SIDE_MPS && behind != a->side;
    if (revise) {
        a->side_guess = false;
        want = behind;
    }
    /* hysteresis: a manoeuvre keeps its side unless that side is blocked while the other is
     * free for AVOID_FLIP_N updates in a row; in an emergency with a moving obstacle, always
     * (the other side is across its path: an obstacle that turned at the robot at its own
     * speed, 0.15 m/s, left the side turned to without a boundary velocity, and the robot,
     * turning back to the other, was caught in 11 of 16 runs; docs/avoidance.md). Only a side
     * taken against this obstacle: one taken against a static one that a moving one then
     * came upon held the robot on the moving one's path (Figs. 32-33, D3 after S1) */
    int8_t best_side = want;
    if (a->active && a->side != 0 && want != 0 && want != a->side && !revise) {
        uint8_t jc = a->side > 0 ? 1u : 0u, jw = want > 0 ? 1u : 0u;
        bool forced = s_t[jc] < AVOID_HORIZON_S && s_t[jw] >= AVOID_HORIZON_S;
        bool keep = a->state == SUR_AVOID_STATE_EMERGENCY && a->side_id == w->prim_id
                    && (w->prim_flags & SUR_OBSTACLE_FLAGS_DYNAMIC);
        if (!keep && forced && ++a->flips >= AVOID_FLIP_N) {
            a->flips = 0;
        } else {
            best_side = a->side;
            if (!forced) {
                a->flips = 0;
            }
        }
    } else {
        a->flips = 0;
    }
    float best_yaw = w->r.yaw;
    if (best_side != 0) {
        uint8_t jb = best_side > 0 ? 1u : 0u;
        best_yaw = s_t[jb] > -2.0f ? w->s_yaw[jb] : a->yaw_cmd; /* none on the kept side now: as before */
    }
    float tl = w->tl, trr = w->trr;
    a->t_left = tl;
    a->t_right = trr;
    float tmax = 0.0f;
    if (f_isfinite(tl)) {
        tmax = tl;
    }
    if (f_isfinite(trr) && trr > tmax) {
        tmax = trr;
    }
    float prim_t = w->prim_t;
    /* emergency: inside the zone, or no time left even for the side this update takes */
    float t_side = best_side > 0 ? trr : (best_side < 0 ? tl : tmax);
    uint8_t zone;
    if (pg->h2 <= 0.0f || prim_t <= t_side) {
        zone = SUR_AVOID_STATE_EMERGENCY;
    } else if ((c->mode == AVOID_MODE_IMMEDIATE || prim_t <= c->k_timing * tmax)
               && (w->prim_n >= AVOID_MATURE_N
                   || pg->ox * pg->ox + pg->oy * pg->oy <= AVOID_STILL_MPS * AVOID_STILL_MPS)) {
        /* (a young track that moves: its velocity is the camera's first guess, the side taken
         * on it would be a guess; a still one is acted on: the rendered camera re-tracks a
         * static sphere often, and waiting on each new track put the robot on it) */
        zone = SUR_AVOID_STATE_AVOID;
    } else {
        zone = SUR_AVOID_STATE_WATCH;
    }
    a->obst_id = w->prim_id;
    a->obst_idx = (uint8_t)w->prim;
    if (zone == SUR_AVOID_STATE_WATCH && !a->active) {
        a->state = zone;
        return;
    }
    if (!a->active) {
        a->manoeuvres++;
    }
    if (!a->active && (w->prim_flags & SUR_OBSTACLE_FLAGS_DYNAMIC)) {
        /* depth change (eqs 4-6, Fig. 9: to let a moving obstacle pass): over or under, when
         * it is done before the zone with the shorter turn's time to spare (should it fail,
         * the turn is left). It had to be quicker than the shorter turn: acting later, when
         * the robot had dived to its cruise depth, the timing turned where immediate went
         * over (head_on_deep, docs/avoidance.md). Not for static ones: the camera sees only
         * part of what may stand on the floor or hang from the surface. */
        float need = AVOID_R_B_M + w->prim_hh + c->margin_m;
        float up = w->prim_z - need, down = w->prim_z + need;
        float tmin = tl < trr ? tl : trr; /* (no turn reachable: none to spare) */
        if (!f_isfinite(tmin)) {
            tmin = 0.0f;
        }
        float best_z = F_NAN, best_tv = F_INF;
        if (up >= c->z_min) {
            best_z = up;
            best_tv = f_abs(w->r.z - up) * (1.0f / AVOID_V_DIVE);
        }
        if (down <= c->z_max && f_abs(w->r.z - down) * (1.0f / AVOID_V_DIVE) < best_tv) {
            best_z = down;
            best_tv = f_abs(w->r.z - down) * (1.0f / AVOID_V_DIVE);
        }
        if (f_isfinite(best_z) && best_tv + tmin < prim_t) {
            a->active = true;
            a->state = SUR_AVOID_STATE_DEPTH;
            a->depth_cmd = best_z;
            a->yaw_cmd = w->r.des_yaw;
            a->side = 0;
            return;
        }
    }
    if (a->state == SUR_AVOID_STATE_DEPTH && a->active) {
        a->yaw_cmd = w->r.des_yaw; /* hold the course, keep the depth */
        return;
    }
    /* give way: a moving obstacle crosses the course and the side behind it is not free (it
     * comes at the robot from the side: passing ahead of it ran the robot along its path,
     * into the wall it went to), or no side is free, while stopping lets it pass by. The
     * robot holds still facing it (it stays in view) until the course is clear. */
    if ((a->state == SUR_AVOID_STATE_GIVE_WAY || (crossing && s_t[behind > 0 ? 1 : 0] < AVOID_HORIZON_S) || (!f0 && !f1))
        && (w->prim_flags & SUR_OBSTACLE_FLAGS_DYNAMIC) && stop_free(w)) {
        a->active = true;
        a->state = SUR_AVOID_STATE_GIVE_WAY;
        a->side = 0;
        a->yaw_cmd = f_atan2(pg->py, pg->px);
        a->depth_cmd = w->depth_des;
        return;
    }
    if (best_side == 0) { /* no boundary reachable at this speed: away from the obstacle */
        best_yaw = f_atan2(-pg->py, -pg->px);
        best_side = a->side != 0 ? a->side : 1;
    }
    if (!a->active || a->side != best_side) { /* the side is taken now (best_side != 0 here) */
        a->side_id = w->prim_id;
        if (!a->active || a->side == 0) {
            /* a first side, not a flip; a guess on a young track, unless it is behind an
             * obstacle crossing faster than the cone's inflation (at sigma_v 0.05 a revision
             * on later noise turned the robot from behind one taken at 0.21 m/s across, sigma
             * 0.075, to ahead of it) */
            a->side_guess = w->prim_n < AVOID_SIDE_N && !(best_side == behind && f_abs(cr) > pg->rv);
        }
    }
    a->active = true;
    a->state = zone == SUR_AVOID_STATE_EMERGENCY ? SUR_AVOID_STATE_EMERGENCY : SUR_AVOID_STATE_AVOID;
    a->side = best_side;
    a->yaw_cmd = best_yaw;
    a->depth_cmd = w->depth_des;
}

bool avoid_continue(avoid_t *a, const avoid_cfg_t *c)
{
    avoid_work_t *w = &a->w;
    if (w->stage != AVOID_STAGE_CANDIDATES) {
        return true;
    }
    /* candidates, one a call: the primary's two boundaries, then those of the next obstacle
     * in conflict when neither is free (at most two obstacles' worth) */
    if (w->k >= 4u) {
        decide(a, c);
        w->stage = AVOID_STAGE_IDLE;
        return true;
    }
    if (w->k == 2u) {
        uint8_t next = 0xFFu;
        if (w->s_t[0] < AVOID_HORIZON_S && w->s_t[1] < AVOID_HORIZON_S) {
            for (uint8_t k = 1; k < OBST_MAX; k++) {
                uint8_t i = (uint8_t)((w->prim + k) % OBST_MAX);
                if (w->conflicts & (1u << i)) {
                    next = i;
                    break;
                }
            }
        }
        if (next == 0xFFu) {
            decide(a, c);
            w->stage = AVOID_STAGE_IDLE;
            return true;
        }
        w->obst_k = next;
    }
    candidate(w, c, w->obst_k, (w->k & 1u) ? 1 : -1, w->k < 2u);
    w->k++;
    return false;
}

bool avoid_update(avoid_t *a, const avoid_cfg_t *c, const obst_table_t *t, const avoid_robot_t *r, float tx,
                  float ty, float tz, float depth_des, uint32_t now_ms, float dt_s)
{
    avoid_begin(a, c, t, r, tx, ty, tz, now_ms, dt_s);
    a->w.depth_des = depth_des;
    while (!avoid_continue(a, c)) {
    }
    return a->w.skip;
}
