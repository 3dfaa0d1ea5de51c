/* fmath.c - see fmath.h. */
#include "fmath.h"

/* atan2(y, x) to within 0.0038 rad (0.22 degrees; a servo's 1 us is 0.18 degrees), in about
 * a fifth of avr-libc's atan2f: atan(z) ~ z (pi/4 + 0.273 (1 - |z|)) on |z| <= 1, the rest by
 * symmetry. 0 for (0, 0). */
/* The comparisons are on the bits (the soft-float ones cost ~50 cycles each): for
 * magnitudes (sign clear) the bits order as the values do, == 0 is bits 0, and x < 0 is the
 * sign set on a non-zero magnitude; a NaN argument gives a NaN either way. */
float f_atan2(float y, float x)
{
    const float pi_4 = 0.78539816f, pi_2 = 1.57079633f, pi = 3.14159265f;
    float ax = f_abs(x), ay = f_abs(y);
    uint32_t bx = f_bits(ax), by = f_bits(ay);
    if (bx == 0u && by == 0u) {
        return 0.0f;
    }
    float a;
    if (by <= bx) {
        float z = ay / ax;
        a = z * (pi_4 + 0.273f * (1.0f - z));
    } else {
        float z = ax / ay;
        a = pi_2 - z * (pi_4 + 0.273f * (1.0f - z));
    }
    if ((f_bits(x) & 0x80000000UL) && bx != 0u) {
        a = pi - a;
    }
    return (f_bits(y) & 0x80000000UL) && by != 0u ? -a : a;
}

/* sin and cos of x (any finite angle) to within 2e-4, a fifth of libm's cost on the AVR:
 * reduced to [-pi, pi], then a 7th-order odd polynomial for sin on [-pi/2, pi/2]. */
static float f_sin_small(float x) /* |x| <= pi/2 */
{
    float x2 = x * x;
    return x * (1.0f - x2 * (0.16666567f - x2 * (0.0083313f - x2 * 0.00019541f)));
}

void f_sincos(float x, float *s, float *c)
{
    const float pi = 3.14159265f, two_pi = 6.28318531f, pi_2 = 1.57079633f;
    while (x > pi) {
        x -= two_pi;
    }
    while (x < -pi) {
        x += two_pi;
    }
    /* sin: fold into [-pi/2, pi/2]; cos(x) = sin(pi/2 - |x|) */
    float xs = x > pi_2 ? pi - x : (x < -pi_2 ? -pi - x : x);
    *s = f_sin_small(xs);
    *c = f_sin_small(pi_2 - f_abs(x));
}

