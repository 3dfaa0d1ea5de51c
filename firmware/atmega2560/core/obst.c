/* obst.c - see obst.h. */
#include "obst.h"

#include <string.h>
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
    obst_t *slot = NULL, *free_slot = NULL, *oldest = NULL;
    for (uint8_t i = 0; i < OBST_MAX; i++) {
        obst_t *o = &t->o[i];
        if (o->used && o->id == r->id) {
            slot = o;
        } else if (!o->used && free_slot == NULL) {
            free_slot = o;
        } else if (o->used && (oldest == NULL || (int32_t)(o->t_ms - oldest->t_ms) < 0)) {
            oldest = o;
        }
    }
    if (r->flags & SUR_OBSTACLE_FLAGS_LOST) {
        if (slot != NULL) {
            slot->lost = true; /* obst_expire decides: in view it goes, out of view it stays */
        }
        return;
    }
    if (slot == NULL) {
        slot = free_slot != NULL ? free_slot : oldest; /* full: the stalest track gives way */
        if (free_slot == NULL) {
            t->dropped++;
        }
    }
    float dt = (float)age * 0.001f;
    float pw[3], vw[3];
    to_world(n, pb, pw);
    to_world(n, vb, vw);
    const float robot[3] = {n->x - n->vx * dt, n->y - n->vy * dt, n->z - n->vz * dt};
    for (uint8_t k = 0; k < 3u; k++) {
        slot->p[k] = robot[k] + pw[k];
        slot->v[k] = vw[k];
    }
    slot->radius_m = r->radius;
    slot->half_height_m = r->half_height;
    slot->sigma_pos_m = r->sigma_pos + n->sigma_h_m;
    slot->sigma_vel_mps = r->sigma_vel;
    slot->t_ms = r->time_boot_ms;
    slot->id = r->id;
    slot->flags = r->flags;
    slot->used = true;
    slot->lost = false;
    t->reports++;
}

bool obst_in_view(const nav_t *n, const float p[3])
{
    float s, c;
    f_sincos(n->yaw, &s, &c);
    float dx = p[0] - n->x, dy = p[1] - n->y;
    float bx = c * dx + s * dy, by = c * dy - s * dx; /* body x, y (level) */
    float r2 = dx * dx + dy * dy;
    return bx > 0.0f && f_abs(by) < OBST_VIEW_TAN * bx && r2 > OBST_VIEW_NEAR_M * OBST_VIEW_NEAR_M
        && r2 < OBST_VIEW_FAR_M * OBST_VIEW_FAR_M;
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
        if (age <= OBST_EXPIRE_MS && !o->lost) {
            continue;
        }
        float dt = (float)age * 0.001f;
        const float p[3] = {o->p[0] + o->v[0] * dt, o->p[1] + o->v[1] * dt, o->p[2]};
        if (obst_in_view(n, p)) {
            o->used = false; /* the camera would see it if it were there */
        }
    }
}
