/* nav.c - see nav.h. */
#include "nav.h"

#include <math.h>
#include <string.h>
#include "fmath.h"
#include "pid.h"

void nav_init(nav_t *n)
{
    memset(n, 0, sizeof *n); /* the nozzles vertical (the mixer's neutral), no thrust */
}

void nav_reset_origin(nav_t *n, const nav_cfg_t *c)
{
    n->x = n->y = 0.0f;
    n->u = n->v = 0.0f;
    n->fx_n = n->fy_n = 0.0f;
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

void nav_depth(nav_t *n, const nav_cfg_t *c, float sensor_depth_m, uint32_t t_ms)
{
    if (!f_isfinite(sensor_depth_m)) {
        return;
    }
    float z = sensor_depth_m + c->depth_ofs_m;
    float dt = (float)(t_ms - n->z_t_ms) * 0.001f; /* unsigned: right across the clock's wrap */
    if (n->have_depth && dt > 0.0f) {
        /* The readings' differences low-passed over NAV_TAU_VZ_S, (dz/dt - vz) dt / (tau +
         * dt): one reading's difference is mostly the sensor's noise (0.2 m/s rms at 21 ms
         * against a 0.04 m/s dive). dt is the readings' real interval (nav.h). */
        n->vz += (z - n->z - n->vz * dt) / (NAV_TAU_VZ_S + dt);
    }
    n->z = z;
    n->z_t_ms = t_ms;
    n->sigma_z_m = c->z_sigma_m;
    n->have_depth = true;
}

/* a * b / 65536: the high word of libgcc's 16 x 16 -> 32 multiply, no shift loop */
static F_NOINLINE int16_t q16(int16_t a, int16_t b)
{
    return (int16_t)(((int32_t)a * b) >> 16);
}

static F_NOINLINE uint16_t uq16(uint16_t a, uint16_t b)
{
    return (uint16_t)(((uint32_t)a * b) >> 16);
}

void nav_actuators(nav_t *n, const nav_cfg_t *c, const uint16_t servo_us[4], const uint16_t motor_us[4], float ft[4],
                   float fz[4])
{
    for (uint8_t i = 0; i < 4u; i++) {
        /* Integers (floats cost ~10,000 cycles a step for the four units). The servo: its
         * angle from the vertical in 1/32 us of pulse (16,000 is pi/2), the lag dt/tau in
         * Q16 (dt < tau / 2: never past the command), at most srv_step a step. */
        int16_t x = n->unit_x[i];
        int16_t d = q16((int16_t)(((int16_t)servo_us[i] - 1500) * 32 - x), c->srv_k_q16);
        d = d > c->srv_step ? c->srv_step : (d < -c->srv_step ? (int16_t)-c->srv_step : d);
        n->unit_x[i] = x = (int16_t)(x + d);
        /* the motor: its pulse above 1000 us in 1/32 us, lagged by NAV_TAU_T */
        int16_t tc = (int16_t)(((int16_t)motor_us[i] - 1000) * 32);
        tc = tc < 0 ? 0 : tc;
        int16_t t = n->unit_tq[i];
        t = c->lag_q16 > 0 ? (int16_t)(t + q16((int16_t)(tc - t), c->lag_q16)) : tc;
        n->unit_tq[i] = t;
        /* sin and cos of pi/2 u, u = |x| / 16,000 (w = u in Q14, at most 16,383; u2 = u^2
         * in Q12, so that u2 * 16 fits 16 bits): minimax polynomials within 7e-5 and 7.4e-4;
         * the nozzle's cos a = -sin(pi/2 u) with x's sign, in Q12, sin a = cos(pi/2 u) in Q14 */
        int16_t ax = x < 0 ? (int16_t)-x : x;
        int16_t w = (int16_t)(ax + q16(ax, 1572));
        int16_t u2 = q16(w, w);
        int16_t p = (int16_t)(10520 - q16(u2, 18838));
        p = (int16_t)(25728 - q16((int16_t)(u2 * 8), (int16_t)(p * 2)));
        int16_t sn = q16(w, p);
        uint16_t qc = (uint16_t)(20076 - q16((int16_t)(u2 * 2), 29630));
        uint16_t cs = (uint16_t)(16384u - uq16((uint16_t)(u2 * 16), qc));
        ft[i] = (float)((int32_t)t * (x < 0 ? sn : (int16_t)-sn)) * c->ft_n_lsb;
        fz[i] = (float)((int32_t)t * cs) * c->fz_n_lsb;
    }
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
    /* The units' structure (mix.h): Fx, Fy come from the tangential parts, Fz from the
     * vertical ones only. */
    float f[3] = {0.0f, 0.0f, 0.0f};
    for (uint8_t i = 0; i < 4u; i++) {
        f[0] += b[0][2u * i] * ft[i];
        f[1] += b[1][2u * i] * ft[i];
        f[2] += b[2][2u * i + 1u] * fz[i];
    }
    /* Body force to the heading frame, small angles: cos ~ 1 - x^2/2, sin ~ x. */
    float th = n->pitch, ph = n->roll;
    float cth = 1.0f - 0.5f * th * th, cph = 1.0f - 0.5f * ph * ph;
    n->fx_n = cth * f[0] + th * ph * f[1] + th * cph * f[2];
    n->fy_n = cph * f[1] - ph * f[2];
    /* A sphere's drag opposes its velocity through the water, with the quadratic part on the
     * speed (not per axis; vz's part too: a dive slows the surge); and turning at r, the
     * body-frame velocity trades between surge and sway while the momentum stays in the
     * water's frame (u' += r v, v' -= r u). */
    float r = n->rate[2];
    float k = c->k_lin + c->k_quad * sqrtf(n->u * n->u + n->v * n->v + n->vz * n->vz);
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
