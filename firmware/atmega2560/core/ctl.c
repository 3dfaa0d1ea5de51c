/* ctl.c - see ctl.h. */
#include "ctl.h"
#include "mav.h"

#include <math.h>
#include <stddef.h>
#include <string.h>
#include "fmath.h"

static float par(const params_t *p, param_id_t id) { return params_get(p, id); }

/* ctl_configure copies runs of parameters into runs of config fields */
typedef char nav_cfg_order[(PARAM_NAV_DR_ERR0 == PARAM_NAV_M_EFF + 6
                            && offsetof(nav_cfg_t, dr_err0) == offsetof(nav_cfg_t, m_eff_kg) + 6u * sizeof(float)) ? 1 : -1];
typedef char wv_order[(PARAM_WV_Z_MAX == PARAM_WV_X_MIN + 5
                       && offsetof(avoid_cfg_t, z_max) == offsetof(avoid_cfg_t, x_min) + 5u * sizeof(float)) ? 1 : -1];

void ctl_configure(ctl_t *c, const params_t *p)
{
    float dhz = par(p, PARAM_PID_D_HZ);
    float tmax = par(p, PARAM_MIX_TMAX);
    /* Torque limits: what two units at full thrust give at the arm's radius; forces 4 T_max. */
    float m_lim = 2.0f * tmax * 0.16f, f_lim = 4.0f * tmax;
    pid_loop_t *l[4] = {&c->roll, &c->pitch, &c->yaw, &c->depth};
    const param_id_t base[4] = {PARAM_ROLL_P, PARAM_PITCH_P, PARAM_YAW_P, PARAM_DEPTH_P};
    for (uint8_t i = 0; i < 4u; i++) {
        float lim = i == 3u ? f_lim : m_lim;
        l[i]->kp = par(p, base[i]);
        l[i]->ki = par(p, (param_id_t)(base[i] + 1));
        l[i]->kd = par(p, (param_id_t)(base[i] + 2));
        l[i]->d_hz = dhz;
        l[i]->i_max = 0.5f * lim;
        l[i]->out_max = lim;
    }
    mix_set_tmax(&c->mix, tmax);
    float *nc = &c->nav_cfg.m_eff_kg; /* m_eff .. dr_err0: the params' order */
    for (uint8_t i = 0; i < 7u; i++) {
        nc[i] = par(p, (param_id_t)(PARAM_NAV_M_EFF + i));
    }
    c->nav_cfg.depth_ofs_m = par(p, PARAM_DEPTH_OFS);
    c->nav_cfg.z_sigma_m = 0.005f;
    const float dt = 1.0f / (float)CTL_TICK_HZ;
    c->nav_cfg.inv_m_eff = 1.0f / c->nav_cfg.m_eff_kg;
    /* the motor's lag over a step: 1 - exp(-dt / tau) to second order (0.1250 for 0.1248 at
     * 0.15 s); a lag under two steps is none */
    float lag = dt / (c->nav_cfg.tau_thrust_s + 0.5f * dt);
    c->nav_cfg.lag_q16 = lag < 0.49f ? (int16_t)(lag * 65536.0f) : 0;
    c->nav_cfg.srv_k_q16 = (int16_t)(dt * (65536.0f / NAV_SERVO_TAU_S) + 0.5f);
    c->nav_cfg.srv_step = (int16_t)(dt * (NAV_SERVO_RPS * 32000.0f / 3.14159265f) + 0.5f);
    c->nav_cfg.ft_n_lsb = tmax * (1.0f / (32000.0f * 4096.0f));
    c->nav_cfg.fz_n_lsb = tmax * (1.0f / (32000.0f * 16384.0f));
    c->guide_cfg = (guide_cfg_t){.cruise_mps = par(p, PARAM_CRUISE_SPD), .slow_r_m = par(p, PARAM_GUIDE_SLOW_R),
                                 .v_min_mps = par(p, PARAM_GUIDE_V_MIN), .rot_rate_rps = par(p, PARAM_GUIDE_ROT),
                                 .turn_err_rad = par(p, PARAM_GUIDE_TURN), .acc_min = par(p, PARAM_GUIDE_ACC_MIN)};
    /* an escape must keep the centre in the work volume (the lab sets it inside the walls) */
    c->avoid_cfg = (avoid_cfg_t){.mode = (uint8_t)par(p, PARAM_AVOID_MODE), .k_timing = par(p, PARAM_AVOID_K),
                                 .k_sigma = par(p, PARAM_AVOID_KSIG), .margin_m = AVOID_MARGIN_M,
                                 .w_max = par(p, PARAM_AVOID_W_MAX), .a_max = par(p, PARAM_AVOID_A_MAX),
                                 .hold_s = AVOID_HOLD_S, .speed_mps = par(p, PARAM_CRUISE_SPD)};
    float *wv = &c->avoid_cfg.x_min; /* x_min .. z_max: the params' order */
    for (uint8_t i = 0; i < 6u; i++) {
        wv[i] = par(p, (param_id_t)(PARAM_WV_X_MIN + i));
    }
}

void ctl_init(ctl_t *c, const params_t *p, uint32_t now_ms)
{
    memset(c, 0, sizeof *c);
    sense_init(&c->sense, now_ms);
    nav_init(&c->nav);
    avoid_init(&c->avoid);
    pid_init(&c->roll, 0, 0, 0, 0, 0, 0, true);
    pid_init(&c->pitch, 0, 0, 0, 0, 0, 0, true);
    pid_init(&c->yaw, 0, 0, 0, 0, 0, 0, true);
    pid_init(&c->depth, 0, 0, 0, 0, 0, 0, false);
    (void)mix_init(&c->mix, par(p, PARAM_MIX_TMAX));
    ctl_configure(c, p);
    mix_neutral(&c->mix, c->pulse_us);
    c->mode = SUR_MODE_IDLE;
    c->last_tick_ms = now_ms;
    hal_pwm_write(c->pulse_us);
}

const SUR_FLASH char *ctl_start_blocker(const ctl_t *c, const params_t *p, uint32_t now_ms)
{
    if (!sense_imu_ok(&c->sense, now_ms, (uint32_t)par(p, PARAM_FS_IMU_MS))) {
        return SUR_FSTR("start refused: no data from the IMU");
    }
    if (!ms5837_ready(&c->sense.baro)) {
        return SUR_FSTR("start refused: depth sensor not ready");
    }
    return NULL;
}

static void reset_loops(ctl_t *c)
{
    c->out_depth = c->out_roll = c->out_pitch = 0.0f;
    pid_reset(&c->roll);
    pid_reset(&c->pitch);
    pid_reset(&c->yaw);
    pid_reset(&c->depth);
}

void ctl_start(ctl_t *c, const params_t *p, const guide_item_t *item, uint16_t seq)
{
    (void)p;
    nav_reset_origin(&c->nav, &c->nav_cfg);
    reset_loops(c);
    avoid_reset(&c->avoid);
    c->mode = SUR_MODE_MISSION;
    ctl_next(c, item, seq);
}

void ctl_next(ctl_t *c, const guide_item_t *item, uint16_t seq)
{
    c->seq = seq;
    guide_start(&c->guide, item, c->nav.yaw);
    avoid_target_changed(&c->avoid);
}

void ctl_set_mode(ctl_t *c, uint8_t mode)
{
    if (mode == SUR_MODE_HOLD) {
        c->hold_x = c->nav.x;
        c->hold_y = c->nav.y;
        c->guide.yaw_hold = c->nav.yaw;
    }
    if (mode != SUR_MODE_MISSION && mode != SUR_MODE_HOLD) {
        reset_loops(c);
    }
    if (mode != SUR_MODE_MISSION) {
        avoid_reset(&c->avoid);
    }
    c->mode = mode;
}

static int sat_of(const mix_t *m, uint8_t axis)
{
    return (m->sat_pos >> axis) & 1u ? 1 : ((m->sat_neg >> axis) & 1u ? -1 : 0);
}

/* Every 4th step (12.5 Hz) asks for an avoidance update, which app_poll runs between steps
 * (ctl_avoid); each step applies its present commands while it manoeuvres. */
static void avoid_apply(ctl_t *c)
{
    guide_t *g = &c->guide;
    if (g->phase != GUIDE_GOTO) {
        return;
    }
    if ((++c->avoid_div & 3u) == 0u) {
        c->avoid_due = true;
    }
    if (c->avoid.active) {
        g->yaw_sp = c->avoid.yaw_cmd;
        g->depth_sp = c->avoid.depth_cmd;
        /* the guidance's speed law, but never below half speed: a robot that stops to turn
         * lets an obstacle that comes at it close in */
        float k = guide_turn_factor(pid_wrap_pi(c->avoid.yaw_cmd - c->nav.yaw), c->guide_cfg.turn_err_rad);
        g->surge_sp = c->avoid.state == SUR_AVOID_STATE_GIVE_WAY ? 0.0f : c->guide_cfg.cruise_mps * (k > 0.5f ? k : 0.5f);
    }
}

static uint8_t avoid_done(ctl_t *c)
{
    uint8_t ev = CTL_EV_NONE;
    if (c->avoid.w.skip) {
        c->avoid.w.skip = false;
        c->skipped_seq = c->seq;
        c->skipped_by = c->avoid.occ_id;
        ev |= CTL_EV_SKIPPED | CTL_EV_DONE; /* the app goes on to the next item */
    }
    if (c->avoid.state != c->avoid_last_state) {
        c->avoid_last_state = c->avoid.state;
        ev |= CTL_EV_AVOID;
    }
    return ev;
}

uint8_t ctl_avoid(ctl_t *c, const obst_table_t *obst, uint32_t now_ms)
{
    if (c->avoid.w.stage != AVOID_STAGE_IDLE) { /* an update in progress: its next part */
        return avoid_continue(&c->avoid, &c->avoid_cfg) ? avoid_done(c) : CTL_EV_NONE;
    }
    if (!c->avoid_due) {
        return CTL_EV_NONE;
    }
    c->avoid_due = false;
    guide_t *g = &c->guide;
    if (c->mode != SUR_MODE_MISSION || g->phase != GUIDE_GOTO) {
        return CTL_EV_NONE;
    }
    float dt = (float)(uint32_t)(now_ms - c->avoid_ms) * 0.001f;
    c->avoid_ms = now_ms;
    if (dt > 0.5f) {
        dt = 4.0f / (float)CTL_TICK_HZ; /* the first update after a pause: one period */
    }
    float dx = g->item.x - c->nav.x, dy = g->item.y - c->nav.y;
    float dh = sqrtf(dx * dx + dy * dy);
    float inv = dh > 1e-3f ? 1.0f / dh : 0.0f;
    avoid_robot_t r = {.x = c->nav.x, .y = c->nav.y, .z = c->nav.z, .yaw = c->nav.yaw,
                       .yaw_rate = c->nav.rate[2], .des_x = dx * inv, .des_y = dy * inv, .des_yaw = g->los_yaw,
                       .des_speed = inv > 0.0f ? g->los_speed : 0.0f};
    avoid_begin(&c->avoid, &c->avoid_cfg, obst, &r, g->item.x, g->item.y, g->item.z, now_ms, dt);
    c->avoid.w.depth_des = g->item.z;
    return c->avoid.w.stage == AVOID_STAGE_IDLE ? avoid_done(c) : CTL_EV_NONE;
}

uint8_t ctl_tick(ctl_t *c, const params_t *p, uint32_t now_ms, float dt_s)
{
    uint8_t ev = CTL_EV_NONE;
    sense_t *s = &c->sense;
    if (s->imu_new & JY901_GOT_ANGLE) {
        nav_attitude(&c->nav, &c->nav_cfg, s->imu.euler_rad, s->imu.rate_rps);
    }
    if (s->imu_new & JY901_GOT_ACCEL) {
        nav_accel(&c->nav, s->imu.accel_mps2);
    }
    s->imu_new = 0;
    if (s->baro_new) {
        nav_depth(&c->nav, &c->nav_cfg, ms5837_depth_m(&s->baro, par(p, PARAM_FLUID_RHO)), s->baro.t_read_ms);
        s->baro_new = false;
    }
    bool active = c->mode == SUR_MODE_MISSION || c->mode == SUR_MODE_HOLD;
    if (active) {
        if (!sense_imu_ok(s, now_ms, (uint32_t)par(p, PARAM_FS_IMU_MS))) {
            c->mode = SUR_MODE_FAULT;
            ev |= CTL_EV_FAULT_IMU;
        } else if (s->baro.failed) {
            c->mode = SUR_MODE_FAULT;
            ev |= CTL_EV_FAULT_DEPTH;
        }
    }
    float surge_sp = 0.0f, yaw_sp = c->nav.yaw, depth_sp = c->nav.z;
    if (c->mode == SUR_MODE_MISSION) {
        bool finished;
        c->guide_cfg.sigma_h_m = c->nav.sigma_h_m;
        if (guide_update(&c->guide, &c->guide_cfg, c->nav.x, c->nav.y, c->nav.z, c->nav.yaw, dt_s, &finished)) {
            c->reached_seq = c->seq;
            ev |= CTL_EV_REACHED;
        }
        avoid_apply(c);
        if (finished) {
            ev |= CTL_EV_DONE; /* the app gives the next item or ends the mission */
        }
        surge_sp = c->guide.surge_sp;
        yaw_sp = c->guide.yaw_sp;
        depth_sp = c->guide.depth_sp;
    } else if (c->mode == SUR_MODE_HOLD) {
        yaw_sp = c->guide.yaw_hold;
        depth_sp = c->guide.depth_sp;
    }
    if (c->mode == SUR_MODE_MISSION || c->mode == SUR_MODE_HOLD) {
        float w[MIX_AXES];
        w[0] = nav_drag_n(&c->nav_cfg, surge_sp) + c->nav_cfg.m_eff_kg * (surge_sp - c->nav.u) * (1.0f / CTL_SPEED_TAU_S);
        w[1] = 0.0f;
        /* Multi-rate: yaw at 50 Hz (the IMU's rate); depth (its sensor gives ~24 Hz), roll
         * and pitch (passively stable: the centre of gravity hangs 2 cm low) at 25 Hz, depth
         * and roll on even ticks, pitch on odd ones; a loop's output holds in between. */
        c->phase ^= 1u;
        if (c->phase) {
            c->out_depth = pid_update(&c->depth, depth_sp, c->nav.z, 2.0f * dt_s, sat_of(&c->mix, 2));
            c->out_roll = pid_update(&c->roll, 0.0f, c->nav.roll, 2.0f * dt_s, sat_of(&c->mix, 3));
        } else {
            c->out_pitch = pid_update(&c->pitch, 0.0f, c->nav.pitch, 2.0f * dt_s, sat_of(&c->mix, 4));
        }
        w[2] = c->out_depth + par(p, PARAM_BUOY_FF);
        w[3] = c->out_roll;
        w[4] = c->out_pitch;
        w[5] = par(p, PARAM_YAW_PID_EN) >= 0.5f ? pid_update(&c->yaw, yaw_sp, c->nav.yaw, dt_s, sat_of(&c->mix, 5)) : 0.0f;
        memcpy(c->wrench, w, sizeof w);
        mix_update(&c->mix, w, c->pulse_us);
    } else {
        memset(c->wrench, 0, sizeof c->wrench);
        mix_neutral(&c->mix, c->pulse_us);
    }
    hal_pwm_write(c->pulse_us);
    float ft[4], fz[4];
    nav_actuators(&c->nav, &c->nav_cfg, &c->pulse_us[HAL_PWM_SERVO0], &c->pulse_us[HAL_PWM_MOTOR0], ft, fz);
    nav_propagate(&c->nav, &c->nav_cfg, ft, fz, (const float(*)[8])c->mix.b, dt_s);
    c->last_tick_ms = now_ms;
    return ev;
}
