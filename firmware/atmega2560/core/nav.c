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
    n->fx_n = n->fy_n = 0.0f;
    n->f_body[0] = n->f_body[1] = n->f_body[2] = 0.0f;
    n->path_m = 0.0f;
    n->yaw_imu_ref = n->yaw - c->yaw0_w_rad + n->yaw_imu_ref; /* the IMU's yaw now */
    n->yaw = c->yaw0_w_rad;
    n->sigma_h_m = c->dr_err0;
    n->wall = 0;
}

void nav_accel(nav_t *n, const float a[3])
{
    if (f_isfinite(a[0]) && f_isfinite(a[1])) {
        n->acc_b[0] = a[0];
        n->acc_b[1] = a[1];
        n->have_acc = true;
    }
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

void nav_propagate(nav_t *n, const nav_cfg_t *c, const float ft[4], const float fz[4], const float b[3][8], float dt_s)
{
    if (!(dt_s > 0.0f) || !(c->m_eff_kg > 0.0f)) {
        return;
    }
    float lag = c->lag_gain;
    /* The units' structure (mix.h): Fx, Fy come from the tangential parts, Fz from the
     * vertical ones only. */
    float cmd[3] = {0.0f, 0.0f, 0.0f};
    for (uint8_t i = 0; i < 4u; i++) {
        cmd[0] += b[0][2u * i] * ft[i];
        cmd[1] += b[1][2u * i] * ft[i];
        cmd[2] += b[2][2u * i + 1u] * fz[i];
    }
    float f[3];
    for (uint8_t k = 0; k < 3u; k++) {
        if (f_isfinite(cmd[k])) {
            n->f_body[k] += lag * (cmd[k] - n->f_body[k]);
        }
        f[k] = n->f_body[k];
    }
    /* Body force to the heading frame, small angles: cos ~ 1 - x^2/2, sin ~ x. */
    float th = n->pitch, ph = n->roll;
    float cth = 1.0f - 0.5f * th * th, cph = 1.0f - 0.5f * ph * ph;
    n->fx_n = cth * f[0] + th * ph * f[1] + th * cph * f[2];
    n->fy_n = cph * f[1] - ph * f[2];
    /* A sphere's drag opposes its velocity through the water, with the quadratic part on the
     * speed (not per axis); and turning at r, the body-frame velocity trades between surge
     * and sway while the momentum stays in the water's frame (u' += r v, v' -= r u). */
    float r = n->rate[2];
    float k = c->k_lin + c->k_quad * sqrtf(n->u * n->u + n->v * n->v);
    float ax = (n->fx_n - k * n->u) * c->inv_m_eff, ay = (n->fy_n - k * n->v) * c->inv_m_eff;
    float du = ax + r * n->v, dv = ay - r * n->u;
    n->u += du * dt_s;
    n->v += dv * dt_s;
    float sy, cy;
    f_sincos(n->yaw, &sy, &cy);
    if (n->have_acc) {
        /* the accelerometer's horizontal acceleration (specific force less gravity's share
         * through pitch and roll, small angles) against the model's, in W */
        n->have_acc = false;
        float ex = n->acc_b[0] - NAV_G * th - ax, ey = n->acc_b[1] + NAV_G * ph - ay;
        float wx = ex * cy - ey * sy, wy = ex * sy + ey * cy;
        if (f_abs(wx) + f_abs(wy) > NAV_CONTACT_A) {
            /* a bump: its direction snapped to the nearest wall's normal */
            uint8_t w = f_abs(wy) > f_abs(wx), m = (uint8_t)(1u << w);
            n->wall |= m;
            n->wall_out = (uint8_t)((w ? wy : wx) > 0.0f ? n->wall_out | m : n->wall_out & ~m);
            n->wall_c[w] = w ? n->y : n->x;
        }
    }
    float vw[2] = {n->u * cy - n->v * sy, n->u * sy + n->v * cy};
    for (uint8_t a = 0; a < 2u; a++) {
        uint8_t m = (uint8_t)(1u << a);
        float vn = vw[a];
        if ((n->wall & m) && ((n->wall_out & m) ? vn < 0.0f : vn > 0.0f)) {
            /* no speed into the wall (pressed against it, or sliding along it): the body
             * velocity less its part along the wall's normal, (cy, -sy) for x, (sy, cy) for y */
            vw[a] = 0.0f;
            n->u -= vn * (a ? sy : cy);
            n->v -= vn * (a ? cy : -sy);
        }
    }
    n->vx = vw[0];
    n->vy = vw[1];
    n->x += vw[0] * dt_s;
    n->y += vw[1] * dt_s;
    for (uint8_t a = 0; a < 2u; a++) {
        uint8_t m = (uint8_t)(1u << a);
        if (!(n->wall & m)) {
            continue; /* no wall held on this axis: nothing to release, no float work */
        }
        float off = (a ? n->y : n->x) - n->wall_c[a];
        if ((n->wall_out & m) ? off > NAV_CONTACT_OFF_M : off < -NAV_CONTACT_OFF_M) {
            n->wall &= (uint8_t)~m;
        }
    }
    n->path_m += (f_abs(n->u) + f_abs(n->v)) * dt_s; /* an upper bound of the path, no sqrt */
    n->sigma_h_m = c->dr_err0 + c->dr_err * n->path_m;
}
