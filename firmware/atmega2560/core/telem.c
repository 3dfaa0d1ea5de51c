/* telem.c - see telem.h. */
#include "telem.h"
#include "app.h"

#include <string.h>

void telem_init(telem_t *t)
{
    t->cam_n = 0;
    for (uint8_t i = 0; i < TEL_STREAMS; i++) {
        t->countdown[i] = (int16_t)(5 + 3 * i); /* spread the streams over the ticks */
    }
}

/* Ticks between two frames of a stream at hz (0: never). */
static uint8_t period(float hz)
{
    if (!(hz > 0.0f)) {
        return 0;
    }
    float n = (float)APP_TICK_HZ / hz;
    return n < 1.0f ? 1u : (n > 250.0f ? 250u : (uint8_t)(n + 0.5f));
}

/* Every stream's countdown runs each tick; one at 0 or below is due and stays so until it is
 * sent (a stream that comes due while another is sent waits a tick, and counts on from when
 * it was due: the waits do not slow it). */
static void count_down(telem_t *t)
{
    for (uint8_t s = 0; s < TEL_STREAMS; s++) {
        if (t->countdown[s] > -100) {
            t->countdown[s]--;
        }
    }
}

/* True when stream s is due: its countdown goes on by the period of hz (0: off, then the rate
 * is looked at again in half a second, and false). */
static bool due(telem_t *t, uint8_t s, float hz)
{
    if (t->countdown[s] > 0) {
        return false;
    }
    uint8_t per = period(hz); /* one division per frame sent, not per tick */
    if (per == 0) {
        t->countdown[s] = 25;
        return false;
    }
    int16_t c = (int16_t)(t->countdown[s] + per);
    t->countdown[s] = c < 1 ? 1 : c;
    return true;
}

static void attitude(const ctl_t *c, const link_t *l, uint32_t now_ms)
{
    mavlink_message_t msg;
    if (!link_can_send(l, MAVLINK_MSG_ID_ATTITUDE_LEN)) {
        return;
    }
    mavlink_msg_attitude_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &msg, now_ms, c->nav.roll, c->nav.pitch, c->nav.yaw,
                                   c->nav.rate[0], c->nav.rate[1], c->nav.rate[2]);
    (void)link_send(l, &msg);
}

static void position(const ctl_t *c, const link_t *l, uint32_t now_ms)
{
    mavlink_message_t msg;
    if (!link_can_send(l, MAVLINK_MSG_ID_LOCAL_POSITION_NED_LEN)) {
        return;
    }
    mavlink_msg_local_position_ned_pack_chan(SUR_SYSID, SUR_COMPID, l->chan, &msg, now_ms, c->nav.x, c->nav.y, c->nav.z,
                                             c->nav.vx, c->nav.vy, c->nav.vz);
    (void)link_send(l, &msg);
}

void telem_tick(telem_t *t, const ctl_t *c, const params_t *p, const link_t *host, const link_t *camera, uint32_t now_ms)
{
    mavlink_message_t msg;
    /* One stream a tick at most (a frame costs 3 to 7 thousand cycles), the camera's first:
     * it removes the robot's own motion with these, and each 100 ms of extrapolating them
     * shows up in its obstacle velocities. (The countdowns used to run only for the streams
     * looked at before the one sent, which slowed every later stream: the camera got its
     * pose at 5.3 Hz of 10.) */
    count_down(t);
    if (due(t, TEL_CAM, params_get(p, PARAM_TEL_CAM_HZ))) {
        /* the period one tick longer for 4 frames, then one shorter for 4 (the rate is kept):
         * the frames' phase walks over the ticks, so the camera, which reads its UART once a
         * frame, sees some arrive just before a read and can tell the clocks' offset
         * (pose.py); at a fixed phase a 10 Hz stream locks to 20 Hz frames, every frame
         * waited a whole frame and the camera put its frames 50 ms early */
        int16_t *cd = &t->countdown[TEL_CAM];
        if (*cd > 1) {
            *cd = (int16_t)((t->cam_n & 4u) ? *cd - 1 : *cd + 1);
        }
        t->cam_n++;
        attitude(c, camera, now_ms);
        position(c, camera, now_ms);
        return;
    }
    if (due(t, TEL_ATT, params_get(p, PARAM_TEL_ATT_HZ))) {
        attitude(c, host, now_ms);
        return;
    }
    if (due(t, TEL_POS, params_get(p, PARAM_TEL_POS_HZ))) {
        position(c, host, now_ms);
        return;
    }
    if (due(t, TEL_EST, params_get(p, PARAM_TEL_POS_HZ) * 0.2f) && link_can_send(host, MAVLINK_MSG_ID_ESTIMATOR_STATUS_LEN)) {
        mavlink_msg_estimator_status_pack_chan(SUR_SYSID, SUR_COMPID, host->chan, &msg, (uint64_t)now_ms * 1000u,
                                               ESTIMATOR_ATTITUDE | ESTIMATOR_VELOCITY_HORIZ | ESTIMATOR_POS_HORIZ_REL
                                                   | ESTIMATOR_POS_VERT_ABS | ESTIMATOR_PRED_POS_HORIZ_REL,
                                               0, 0, 0, 0, 0, 0, c->nav.sigma_h_m, c->nav.sigma_z_m);
        (void)link_send(host, &msg);
        return;
    }
    if (due(t, TEL_SRV, params_get(p, PARAM_TEL_SRV_HZ)) && link_can_send(host, MAVLINK_MSG_ID_SERVO_OUTPUT_RAW_LEN)) {
        const uint16_t *u = c->pulse_us;
        mavlink_msg_servo_output_raw_pack_chan(SUR_SYSID, SUR_COMPID, host->chan, &msg, now_ms * 1000u, 0, u[0], u[1], u[2],
                                               u[3], u[4], u[5], u[6], u[7], 0, 0, 0, 0, 0, 0, 0, 0);
        (void)link_send(host, &msg);
        return;
    }
    if (due(t, TEL_PRS, params_get(p, PARAM_TEL_PRS_HZ)) && link_can_send(host, MAVLINK_MSG_ID_SCALED_PRESSURE_LEN)) {
        const ms5837_t *b = &c->sense.baro;
        float p_hpa = (float)b->p_mbar10 / 10.0f;
        float diff = b->readings >= MS5837_SURFACE_SAMPLES ? p_hpa - b->p_surface_pa / 100.0f : 0.0f;
        mavlink_msg_scaled_pressure_pack_chan(SUR_SYSID, SUR_COMPID, host->chan, &msg, now_ms, p_hpa, diff,
                                              (int16_t)b->temp_c100, 0);
        (void)link_send(host, &msg);
    }
}
