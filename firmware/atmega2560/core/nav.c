/* nav.c - see nav.h. */
#include "nav.h"

#include <math.h>
#include <string.h>
#include "fmath.h"
#include "pid.h"

void nav_init(nav_t *n)
{
    memset(n, 0, sizeof *n);
}

void nav_reset_origin(nav_t *n, const nav_cfg_t *c)
{
    n->x = n->y = 0.0f;
    n->u = n->v = 0.0f;
    n->path_m = 0.0f;
    n->yaw_imu_ref = n->yaw - c->yaw0_w_rad + n->yaw_imu_ref; /* the IMU's yaw now */
    n->yaw = c->yaw0_w_rad;
    n->sigma_h_m = c->dr_err0;
}

void nav_attitude(nav_t *n, const nav_cfg_t *c, const float e[3], const float r[3])
{
    if (!f_isfinite(e[0]) || !f_isfinite(e[1]) || !f_isfinite(e[2])) {
        return;
    }
    n->roll = e[0];
    n->pitch = e[1];
    n->yaw = pid_wrap_pi(e[2] - n->yaw_imu_ref + c->yaw0_w_rad);
    for (uint8_t k = 0; k < 3u; k++) {
        n->rate[k] = f_isfinite(r[k]) ? r[k] : 0.0f;
    }
    n->have_att = true;
}

void nav_depth(nav_t *n, const nav_cfg_t *c, float sensor_depth_m, float dt_s)
{
    if (!f_isfinite(sensor_depth_m)) {
        return;
    }
    float z = sensor_depth_m + c->depth_ofs_m;
    if (n->have_depth && dt_s > 0.0f) {
        n->vz = (z - n->z_last) / dt_s;
    }
    n->z = n->z_last = z;
    n->sigma_z_m = c->z_sigma_m;
    n->have_depth = true;
}

float nav_drag_n(const nav_cfg_t *c, float u)
{
    return c->k_lin * u + c->k_quad * u * f_abs(u);
}

void nav_propagate(nav_t *n, const nav_cfg_t *c, float fx_n, float fy_n, float dt_s)
{
    if (!(dt_s > 0.0f) || !f_isfinite(fx_n) || !f_isfinite(fy_n) || !(c->m_eff_kg > 0.0f)) {
        return;
    }
    n->u += (fx_n - nav_drag_n(c, n->u)) / c->m_eff_kg * dt_s;
    n->v += (fy_n - nav_drag_n(c, n->v)) / c->m_eff_kg * dt_s;
    float cy = cosf(n->yaw), sy = sinf(n->yaw);
    n->vx = n->u * cy - n->v * sy;
    n->vy = n->u * sy + n->v * cy;
    n->x += n->vx * dt_s;
    n->y += n->vy * dt_s;
    n->path_m += sqrtf(n->vx * n->vx + n->vy * n->vy) * dt_s;
    n->sigma_h_m = c->dr_err0 + c->dr_err * n->path_m;
}
