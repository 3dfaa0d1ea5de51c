/* mix.c - see mix.h. */
#include "mix.h"
#include "hal.h"

#include <math.h>
#include <string.h>
#include "fmath.h"

#define PI_F 3.14159265358979f
#define DEG(d) ((float)(d) * (PI_F / 180.0f))
#define T_EPS_N 0.01f /* below this a unit is off and its servo stays */
#define US_PER_RAD (1000.0f / PI_F) /* a servo's pulse: 1000 us over its pi of travel */
#define MIX_SAME 1e-5f /* entries of a column this close (relative) are one magnitude */

/* nz_row packs a row and a magnitude index in 3 bits each */
typedef char mix_rows_fit[2u * MIX_UNITS <= 8u ? 1 : -1];

/* The geometry of SUR IV (DESIGN.md): front-right, rear-right, rear-left, front-left. */
static const SUR_FLASH mix_unit_t frame[MIX_UNITS] = {
    {DEG(45), 0.16f, 0.08f},
    {DEG(135), 0.16f, 0.08f},
    {DEG(225), 0.16f, 0.08f},
    {DEG(315), 0.16f, 0.08f},
};

void mix_frame(uint8_t i, mix_unit_t *u)
{
    *u = frame[i < MIX_UNITS ? i : 0];
}

/* Column j of B: the wrench of a unit force in component j. */
static void column(uint8_t j, float col[MIX_AXES])
{
    mix_unit_t u = frame[j / 2u];
    float s = sinf(u.azimuth_rad), c = cosf(u.azimuth_rad);
    if ((j & 1u) == 0) { /* tangential: force t = (-s, c, 0) at r = (R c, R s, h); r x t */
        col[0] = -s; col[1] = c; col[2] = 0.0f;
        col[3] = -u.h_m * c; col[4] = -u.h_m * s; col[5] = u.r_m;
    } else {             /* vertical: force z = (0, 0, 1); r x z */
        col[0] = 0.0f; col[1] = 0.0f; col[2] = 1.0f;
        col[3] = u.r_m * s; col[4] = -u.r_m * c; col[5] = 0.0f;
    }
}

/* In each column, the entries of one magnitude (the frame's symmetry: within MIX_SAME of
 * each other) share one product |m| w_k, each added with its sign: nz_val becomes the
 * distinct magnitudes (in place: never more of them than entries read), nz_row gets which. */
static F_NOINLINE void group(mix_t *x)
{
    uint8_t e = 0, ng = 0;
    for (uint8_t c = 0; c < MIX_AXES; c++) {
        uint8_t g0 = ng;
        for (; e < x->nz_end[c]; e++) {
            float v = x->nz_val[e], mag = f_abs(v);
            uint8_t g = g0;
            while (g < ng && !(f_abs(x->nz_val[g] - mag) <= MIX_SAME * mag)) {
                g++;
            }
            if (g == ng) {
                x->nz_val[ng++] = mag;
            }
            x->nz_row[e] = (uint8_t)(x->nz_row[e] | (uint8_t)((g - g0) << 3) | (v < 0.0f ? MIX_NZ_NEG : 0u));
        }
        x->nz_gend[c] = ng;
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
    float (*b)[2u * MIX_UNITS] = x->b;
    for (uint8_t j = 0; j < 2u * MIX_UNITS; j++) {
        float col[MIX_AXES];
        column(j, col);
        for (uint8_t r = 0; r < MIX_AXES; r++) {
            b[r][j] = col[r];
        }
    }
    /* a = B B^T | I, Gauss-Jordan with partial pivoting -> (B B^T)^-1 */
    float a[MIX_AXES][2u * MIX_AXES];
    for (uint8_t r = 0; r < MIX_AXES; r++) {
        for (uint8_t c = 0; c < MIX_AXES; c++) {
            float acc = 0.0f;
            for (uint8_t k = 0; k < 2u * MIX_UNITS; k++) {
                acc += b[r][k] * b[c][k];
            }
            a[r][c] = acc;
            a[r][MIX_AXES + c] = (r == c) ? 1.0f : 0.0f;
        }
    }
    for (uint8_t p = 0; p < MIX_AXES; p++) {
        uint8_t best = p;
        for (uint8_t r = (uint8_t)(p + 1u); r < MIX_AXES; r++) {
            if (f_abs(a[r][p]) > f_abs(a[best][p])) {
                best = r;
            }
        }
        if (f_abs(a[best][p]) < 1e-6f) {
            return -1;
        }
        if (best != p) {
            for (uint8_t c = 0; c < 2u * MIX_AXES; c++) {
                float t = a[p][c];
                a[p][c] = a[best][c];
                a[best][c] = t;
            }
        }
        float inv = 1.0f / a[p][p];
        for (uint8_t c = 0; c < 2u * MIX_AXES; c++) {
            a[p][c] *= inv;
        }
        for (uint8_t r = 0; r < MIX_AXES; r++) {
            if (r != p && a[r][p] != 0.0f) {
                float f = a[r][p];
                for (uint8_t c = 0; c < 2u * MIX_AXES; c++) {
                    a[r][c] -= f * a[p][c];
                }
            }
        }
    }
    /* M = B^T (B B^T)^-1, kept only as its non-zero entries */
    float m[2u * MIX_UNITS][MIX_AXES];
    for (uint8_t j = 0; j < 2u * MIX_UNITS; j++) {
        for (uint8_t c = 0; c < MIX_AXES; c++) {
            float acc = 0.0f;
            for (uint8_t k = 0; k < MIX_AXES; k++) {
                acc += b[k][j] * a[k][MIX_AXES + c];
            }
            m[j][c] = acc;
        }
    }
    /* The non-zero entries: what the symmetry makes 0 comes out below 1e-6 of the largest. */
    float big = 0.0f;
    for (uint8_t j = 0; j < 2u * MIX_UNITS; j++) {
        for (uint8_t c = 0; c < MIX_AXES; c++) {
            if (f_abs(m[j][c]) > big) {
                big = f_abs(m[j][c]);
            }
        }
    }
    uint8_t n = 0;
    for (uint8_t c = 0; c < MIX_AXES; c++) {
        for (uint8_t j = 0; j < 2u * MIX_UNITS; j++) {
            if (f_abs(m[j][c]) > 1e-6f * big) {
                x->nz_val[n] = m[j][c];
                x->nz_row[n] = j;
                n++;
            }
        }
        x->nz_end[c] = n;
    }
    group(x);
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
