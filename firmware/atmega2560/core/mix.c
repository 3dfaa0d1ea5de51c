/* mix.c - see mix.h. */
#include "mix.h"
#include "hal.h"

#include <math.h>
#include <string.h>
#include "fmath.h"
#include "mix_table.h" /* generated: tools/gen_mix.py */

#define PI_F 3.14159265358979f
#define T_EPS_N 0.01f /* below this a unit is off and its servo stays */
#define US_PER_RAD (1000.0f / PI_F) /* a servo's pulse: 1000 us over its pi of travel */

/* nz_row packs a row and a magnitude index in 3 bits each */
typedef char mix_rows_fit[2u * MIX_UNITS <= 8u ? 1 : -1];
typedef char mix_tab_fits[MIX_TAB_NNZ <= 2u * MIX_UNITS * MIX_AXES ? 1 : -1];

void mix_frame(uint8_t i, mix_unit_t *u)
{
    *u = mix_tab_frame[i < MIX_UNITS ? i : 0];
}

/* n bytes from a table in SUR_FLASH (a plain loop: memcpy would read RAM on the AVR). */
static void copy_table(void *dst, const SUR_FLASH void *src, uint16_t n)
{
    uint8_t *d = dst;
    const SUR_FLASH uint8_t *s = src;
    while (n-- > 0u) {
        *d++ = *s++;
    }
}

void mix_set_tmax(mix_t *x, float t_max_n)
{
    x->t_max_n = t_max_n;
    x->c_tmax2 = t_max_n * t_max_n;
    x->c_us_per_n = t_max_n > 0.0f ? 1000.0f / t_max_n : 0.0f;
}

int mix_init(mix_t *x, float t_max_n)
{
    memset(x, 0, sizeof *x);
    mix_set_tmax(x, t_max_n);
    for (uint8_t i = 0; i < MIX_UNITS; i++) {
        x->alpha_rad[i] = PI_F / 2.0f;
    }
    copy_table(x->b, mix_tab_b, sizeof mix_tab_b);
    copy_table(x->nz_val, mix_tab_nz_val, sizeof mix_tab_nz_val);
    copy_table(x->nz_row, mix_tab_nz_row, sizeof mix_tab_nz_row);
    copy_table(x->nz_end, mix_tab_nz_end, sizeof mix_tab_nz_end);
    copy_table(x->nz_gend, mix_tab_nz_gend, sizeof mix_tab_nz_gend);
    return 0;
}

/* 1000 us + x k (us, k: us per unit of x) rounded, within 1000..2000 us. */
static F_NOINLINE uint16_t pulse(float x, float k)
{
    float v = x * k;
    if (!(v > 0.0f)) {
        return 1000u;
    }
    if (v > 1000.0f) {
        v = 1000.0f;
    }
    return (uint16_t)(1000u + (uint16_t)(v + 0.5f));
}

void mix_update(mix_t *x, const float wrench[MIX_AXES], uint16_t pulse_us[2u * MIX_UNITS])
{
    float w[MIX_AXES];
    for (uint8_t k = 0; k < MIX_AXES; k++) {
        w[k] = f_isfinite(wrench[k]) ? wrench[k] : 0.0f;
    }
    /* u = M w, a column at a time (a part that is 0 adds nothing), one product per magnitude */
    float u[2u * MIX_UNITS] = {0};
    const uint8_t *row = x->nz_row;
    uint8_t e = 0, g = 0;
    for (uint8_t k = 0; k < MIX_AXES; k++) {
        uint8_t end = x->nz_end[k], gend = x->nz_gend[k];
        float wk = w[k];
        if (wk == 0.0f) {
            e = end;
            g = gend;
            continue;
        }
        float p[2u * MIX_UNITS]; /* the column's products, one per magnitude */
        for (uint8_t i = 0; g < gend; g++, i++) {
            p[i] = x->nz_val[g] * wk;
        }
        for (; e < end; e++) {
            uint8_t r = row[e];
            float v = p[(r >> 3) & 7u];
            if (r & MIX_NZ_NEG) {
                u[r & 7u] -= v;
            } else {
                u[r & 7u] += v;
            }
        }
    }
    bool clipped = false;
    for (uint8_t j = 1; j < 2u * MIX_UNITS; j += 2u) {
        if (u[j] < 0.0f) {
            u[j] = 0.0f; /* the nozzles push down only */
            clipped = true;
        }
    }
    float worst = 0.0f;
    float t2[MIX_UNITS];
    for (uint8_t i = 0; i < MIX_UNITS; i++) {
        t2[i] = u[2u * i] * u[2u * i] + u[2u * i + 1u] * u[2u * i + 1u];
        if (t2[i] > worst) {
            worst = t2[i];
        }
    }
    float scale = 1.0f;
    bool scaled = worst > x->c_tmax2; /* else the unit forces stay as they are (a factor 1) */
    if (scaled) {
        scale = x->t_max_n / sqrtf(worst);
    }
    bool shrunk = scaled && scale < 1.0f;
    x->sat_pos = x->sat_neg = 0;
    for (uint8_t k = 0; k < MIX_AXES; k++) {
        bool flag = shrunk || (clipped && (k == 2u || k == 3u || k == 4u));
        if (flag && w[k] > 0.0f) {
            x->sat_pos |= (uint8_t)(1u << k);
        } else if (flag && w[k] < 0.0f) {
            x->sat_neg |= (uint8_t)(1u << k);
        }
    }
    for (uint8_t i = 0; i < MIX_UNITS; i++) {
        float ft = u[2u * i], fz = u[2u * i + 1u], t = sqrtf(t2[i]);
        if (scaled) {
            ft *= scale;
            fz *= scale;
            t *= scale;
        }
        bool any = t2[i] > 0.0f;
        x->unit_ft[i] = any ? ft : 0.0f;
        x->unit_fz[i] = any ? fz : 0.0f;
        x->thrust_n[i] = t;
        bool on = t > T_EPS_N;
        if (on) {
            x->alpha_rad[i] = f_atan2(fz, ft); /* fz >= 0: in [0, pi] */
        }
        pulse_us[HAL_PWM_SERVO0 + i] = pulse(x->alpha_rad[i], US_PER_RAD);
        pulse_us[HAL_PWM_MOTOR0 + i] = on ? pulse(t, x->c_us_per_n) : 1000u;
    }
}

void mix_neutral(mix_t *x, uint16_t pulse_us[2u * MIX_UNITS])
{
    for (uint8_t i = 0; i < MIX_UNITS; i++) {
        x->thrust_n[i] = 0.0f;
        pulse_us[HAL_PWM_SERVO0 + i] = pulse(x->alpha_rad[i], US_PER_RAD);
        pulse_us[HAL_PWM_MOTOR0 + i] = 1000u;
    }
    for (uint8_t i = 0; i < MIX_UNITS; i++) {
        x->unit_ft[i] = x->unit_fz[i] = 0.0f;
    }
    x->sat_pos = x->sat_neg = 0;
}
