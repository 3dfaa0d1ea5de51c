/*
 * pid.h - one PID loop: derivative on the measurement through a first-order filter, an
 * integrator limit, anti-windup from the actuator's saturation, dt per call.
 *
 * u = kp e + ki integral(e) - kd d(measurement)/dt, e = setpoint - measurement (wrapped to
 * +-pi for angles). While the output saturates in a direction, the integrator may only move
 * back from it (ArduPilot's AC_PID rule). A non-finite input, gain or dt returns 0 and
 * leaves the state as it was (PX4 commits the integral only when it is finite).
 */
#ifndef SUR_PID_H
#define SUR_PID_H

#include <stdbool.h>

typedef struct {
    float kp, ki, kd;
    float d_hz;      /* derivative filter cut-off, Hz (0: unfiltered) */
    float i_max;     /* |ki * integral| limit, output units */
    float out_max;   /* |u| limit, output units */
    bool wrap;       /* e is an angle: wrapped to [-pi, pi) */
    /* state */
    float integ;     /* ki * integral(e), output units */
    float d_filt;    /* filtered d(measurement)/dt */
    float last_meas;
    bool primed;     /* last_meas holds a value */
    /* cached for the last dt and d_hz (the step's period does not change): 1/dt, filter gain */
    float c_dt, c_dhz, c_inv_dt, c_alpha;
} pid_loop_t;

/* Gains and limits; the state starts at rest. */
void pid_init(pid_loop_t *p, float kp, float ki, float kd, float d_hz, float i_max, float out_max, bool wrap);

/* Forgets the integral and the derivative history. */
void pid_reset(pid_loop_t *p);

/* One step. sat: +1 when the actuator saturated positive last step, -1 negative, 0 none. */
float pid_update(pid_loop_t *p, float setpoint, float measurement, float dt_s, int sat);

/* x wrapped to [-pi, pi). */
float pid_wrap_pi(float x);

#endif /* SUR_PID_H */
