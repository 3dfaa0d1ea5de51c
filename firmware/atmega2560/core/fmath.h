/* fmath.h - float classification without double promotion: avr-libc's isnan()/isfinite()
 * take a double (== float there, but -Wdouble-promotion rightly flags the conversion). */
#ifndef SUR_FMATH_H
#define SUR_FMATH_H

#include <stdbool.h>
#include <stdint.h>

#define f_isnan(x) __builtin_isnan(x)
/* A float's bits (IEEE 754 single): tests on them cost a few cycles where the soft-float
 * comparisons cost ~50 each. */
static inline __attribute__((always_inline)) uint32_t f_bits(float x)
{
    union { float f; uint32_t u; } v;
    v.f = x;
    return v.u;
}

/* Finite: the exponent bits are not all ones. On the AVR the builtin becomes two soft-float
 * comparisons (~110 cycles), and the 50 Hz step makes ~40. */
static inline __attribute__((always_inline)) bool f_isfinite_bits(float x)
{
    return (f_bits(x) & 0x7F800000UL) != 0x7F800000UL;
}
#define f_isfinite(x) f_isfinite_bits(x)
#define F_NAN __builtin_nanf("")
#define F_INF __builtin_inff()
#define F_NOINLINE __attribute__((noinline)) /* where code size matters more than a call */
#define f_abs(x) __builtin_fabsf(x)

/* atan2(y, x) to within 0.0038 rad (0.22 degrees; a servo's 1 us is 0.18 degrees), in about
 * a fifth of avr-libc's atan2f: atan(z) ~ z (pi/4 + 0.273 (1 - |z|)) on |z| <= 1, the rest by
 * symmetry. 0 for (0, 0). (fmath.c: one copy in flash, not one per caller.) */
float f_atan2(float y, float x);

/* sin and cos of x (any finite angle) to within 2e-4, a fifth of libm's cost on the AVR:
 * reduced to [-pi, pi], then a 7th-order odd polynomial for sin on [-pi/2, pi/2]. */
void f_sincos(float x, float *s, float *c);

#endif
