/* guide.c - see guide.h. */
#include "guide.h"

#include <math.h>
#include "fmath.h"
#include "pid.h"

#define TWO_PI_F 6.28318530717959f
#define LOS_MIN_M 0.03f /* closer than this the bearing means nothing: keep the heading */

void guide_start(guide_t *g, const guide_item_t *item, float yaw_now)
{
    g->phase = GUIDE_GOTO;
    g->item = *item;
    g->t_phase_s = 0.0f;
    g->turned_rad = 0.0f;
    g->yaw_sp = yaw_now;
    g->yaw_hold = yaw_now;
    g->yaw_rate_ff = 0.0f;
    g->surge_sp = 0.0f;
    g->depth_sp = item->z;
    g->best_m = 1e9f;
    g->receding = 0;
}

float guide_turn_factor(float err, float turn_err)
{
    float ae = f_abs(err);
    return ae <= turn_err ? 1.0f : (ae >= 2.0f * turn_err ? 0.0f : 2.0f - ae / turn_err);
}

bool guide_update(guide_t *g, const guide_cfg_t *c, float x, float y, float z, float yaw, float dt_s, bool *finished)
{
    *finished = false;
    float dx = g->item.x - x, dy = g->item.y - y, dz = g->item.z - z;
    float dh = sqrtf(dx * dx + dy * dy);
    g->dist_m = sqrtf(dh * dh + dz * dz);
    g->depth_sp = g->item.z;
    g->t_phase_s += dt_s;
    switch (g->phase) {
    case GUIDE_GOTO: {
        float need = g->item.accept_m - c->sigma_h_m;
        if (need < c->acc_min * g->item.accept_m) {
            need = c->acc_min * g->item.accept_m;
        }
        if (g->dist_m < g->best_m) {
            g->best_m = g->dist_m;
            g->receding = 0;
        } else if (g->dist_m <= 0.5f * (need + g->item.accept_m) && g->receding < 255u
                   && g->t_phase_s >= GUIDE_PASS_MIN_S) { /* not the bobbing of a robot at rest */
            g->receding++;
        }
        if (g->dist_m <= need || g->receding >= GUIDE_PASS_TICKS) {
            g->phase = g->item.turns > 0.0f ? GUIDE_ROTATE : GUIDE_HOLD;
            g->t_phase_s = 0.0f;
            g->yaw_hold = yaw;
            g->yaw_sp = yaw;
            g->surge_sp = 0.0f;
            return true;
        }
        if (dh > LOS_MIN_M) {
            g->yaw_sp = f_atan2(dy, dx);
        }
        g->los_yaw = g->yaw_sp;
        float err = pid_wrap_pi(g->yaw_sp - yaw);
        float v = c->cruise_mps;
        if (dh < c->slow_r_m && c->slow_r_m > 0.0f) {
            v = c->cruise_mps * dh / c->slow_r_m;
            if (v < c->v_min_mps) {
                v = c->v_min_mps;
            }
        }
        /* Turn first, then swim: full speed within GUIDE_TURN_ERR, none beyond twice it.
         * A turn at speed carries the robot sideways, which dead reckoning cannot see. */
        g->los_speed = v;
        g->surge_sp = v * guide_turn_factor(err, c->turn_err_rad);
        g->yaw_rate_ff = 0.0f;
        return false;
    }
    case GUIDE_HOLD:
        g->surge_sp = 0.0f;
        g->yaw_sp = g->yaw_hold;
        if (g->t_phase_s >= g->item.hold_s) {
            *finished = true;
        }
        return false;
    case GUIDE_ROTATE: {
        g->surge_sp = 0.0f;
        float goal = g->item.turns * TWO_PI_F;
        float step = c->rot_rate_rps * dt_s;
        if (g->turned_rad + step >= goal) {
            step = goal - g->turned_rad;
        }
        g->turned_rad += step;
        g->yaw_sp = pid_wrap_pi(g->yaw_sp + step);
        g->yaw_rate_ff = g->turned_rad < goal ? c->rot_rate_rps : 0.0f;
        if (g->turned_rad >= goal && f_abs(pid_wrap_pi(g->yaw_sp - yaw)) < 0.15f) {
            *finished = true;
        }
        return false;
    }
    case GUIDE_DONE:
    default:
        g->surge_sp = 0.0f;
        g->yaw_rate_ff = 0.0f;
        return false;
    }
}
