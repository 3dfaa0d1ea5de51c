/* pid.c - see pid.h. */
#include "pid.h"

#include "fmath.h"

#define PI_F 3.14159265358979f
#define TWO_PI_F 6.28318530717959f

void pid_init(pid_loop_t *p, float kp, float ki, float kd, float d_hz, float i_max, float out_max, bool wrap)
{
    *p = (pid_loop_t){.kp = kp, .ki = ki, .kd = kd, .d_hz = d_hz, .i_max = i_max, .out_max = out_max, .wrap = wrap};
}

void pid_reset(pid_loop_t *p)
{
    p->integ = 0.0f;
    p->d_filt = 0.0f;
    p->primed = false;
}

float pid_wrap_pi(float x)
{
    if (!f_isfinite(x)) {
        return x;
    }
    while (x >= PI_F) {
        x -= TWO_PI_F;
    }
    while (x < -PI_F) {
        x += TWO_PI_F;
    }
    return x;
}

static float clampf(float x, float lim)
{
    return x > lim ? lim : (x < -lim ? -lim : x);
}

float pid_update(pid_loop_t *p, float setpoint, float measurement, float dt_s, int sat)
{
    /* (The gains are finite: the parameters' limits say so; pid_init takes them from there.) */
    if (!f_isfinite(setpoint) || !f_isfinite(measurement) || !(dt_s > 0.0f) || !f_isfinite(dt_s)) {
        return 0.0f;
    }
    float e = setpoint - measurement;
    if (p->wrap) {
        e = pid_wrap_pi(e);
    }
    /* Derivative on the measurement (no kick when the setpoint steps), low-pass filtered. */
    if (dt_s != p->c_dt || p->d_hz != p->c_dhz) { /* two divisions, once */
        p->c_dt = dt_s;
        p->c_dhz = p->d_hz;
        p->c_inv_dt = 1.0f / dt_s;
        p->c_alpha = p->d_hz > 0.0f ? dt_s / (1.0f / (TWO_PI_F * p->d_hz) + dt_s) : 1.0f;
    }
    float d = 0.0f;
    if (p->primed) {
        float dm = measurement - p->last_meas;
        if (p->wrap) {
            dm = pid_wrap_pi(dm);
        }
        float raw = dm * p->c_inv_dt;
        d = p->d_filt + p->c_alpha * (raw - p->d_filt);
    }
    /* Integrator: not further into a saturation. */
    float step = p->ki * e * dt_s;
    float integ = p->integ;
    if (!((sat > 0 && step > 0.0f) || (sat < 0 && step < 0.0f))) {
        integ = clampf(integ + step, p->i_max);
    }
    float u = p->kp * e + integ - p->kd * d;
    if (!f_isfinite(u) || !f_isfinite(integ) || !f_isfinite(d)) {
        return 0.0f;
    }
    p->integ = integ;
    p->d_filt = d;
    p->last_meas = measurement;
    p->primed = true;
    return clampf(u, p->out_max);
}
