/* fmath.h - float classification without double promotion: avr-libc's isnan()/isfinite()
 * take a double (== float there, but -Wdouble-promotion rightly flags the conversion). */
#ifndef SUR_FMATH_H
#define SUR_FMATH_H

#define f_isnan(x) __builtin_isnan(x)
#define f_isfinite(x) __builtin_isfinite(x)
#define F_NAN __builtin_nanf("")
#define f_abs(x) __builtin_fabsf(x)

#endif
