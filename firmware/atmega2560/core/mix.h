/*
 * mix.h - thruster mixing for SUR IV's four vectored water-jets.
 *
 * Each unit i sits at azimuth psi_i around the body z axis, radius R, height h (z down), and
 * pushes with thrust T_i >= 0 along a nozzle that its servo turns in the vertical plane
 * through the tangent t_i = (-sin psi_i, cos psi_i, 0): F_i = T_i (cos a_i t_i + sin a_i z_B),
 * a_i in [0, pi] (0: along +t_i, pi/2: straight down, pi: along -t_i). So each unit gives a
 * 2D force (tangential f_t, vertical f_z >= 0). The frame table (tools/gen_mix.py) holds the
 * geometry; the 6 x 8 effectiveness matrix B (wrench = B u, u = (f_t0, f_z0, ..., f_t3, f_z3))
 * and its pseudo-inverse M = B^T (B B^T)^-1 are computed from it at build time (float64,
 * rounded to float; build/gen/fw/mix_table.h, in flash) and copied at init.
 *
 * Per step: u = M w over M's non-zero entries, a wrench part's column at a time, one
 * product per distinct magnitude in the column (the frame's symmetry: 6 products and 24
 * signed additions for this geometry, fewer when a wrench part is 0, as the sway demand
 * always is); vertical parts below 0 are clipped (the nozzles
 * cannot push up: the robot rises on its buoyancy) and flag Fz, Mx, My; if a unit then
 * needs more than T_max, every component is scaled by the same factor, which keeps the
 * wrench's direction, and every demanded axis is flagged in its demand's direction. Servo
 * angle a_i = atan2(f_z, f_t) and thrust T_i = hypot(f_t, f_z) become pulses: servo
 * 1000 + 1000 a/pi us, motor 1000 + 1000 T/T_max us (the ESC's thrust taken as linear in
 * its command). A unit with almost no thrust keeps its servo where it was.
 */
#ifndef SUR_MIX_H
#define SUR_MIX_H

#include <stdbool.h>
#include <stdint.h>

#define MIX_UNITS 4u
#define MIX_AXES 6u /* Fx, Fy, Fz (N, body), Mx, My, Mz (N m, body) */

typedef struct {
    float azimuth_rad, r_m, h_m;
} mix_unit_t;

#define MIX_NZ_NEG 0x80u

typedef struct {
    float b[MIX_AXES][2u * MIX_UNITS]; /* the effectiveness matrix */
    /* the pseudo-inverse M's non-zero entries (the geometry leaves 32 of 48), walked per step
     * column by column: wrench part k's entries end before nz_end[k], its distinct magnitudes
     * (nz_val) before nz_gend[k]; an entry (nz_row) is its row (bits 0-2), which of its
     * column's magnitudes (bits 3-5) and MIX_NZ_NEG for a negative one */
    float nz_val[2u * MIX_UNITS * MIX_AXES];
    uint8_t nz_row[2u * MIX_UNITS * MIX_AXES], nz_end[MIX_AXES], nz_gend[MIX_AXES];
    float t_max_n;
    float c_tmax2, c_us_per_n; /* t_max_n's square and 1000 us / t_max_n (mix_set_tmax) */
    float alpha_rad[MIX_UNITS];        /* last servo angle of each unit */
    /* results of the last mix_update */
    float thrust_n[MIX_UNITS];
    float unit_ft[MIX_UNITS], unit_fz[MIX_UNITS]; /* each unit's commanded force (tangential, down) */
    uint8_t sat_pos, sat_neg;          /* bit j: axis j saturated in + / - direction */
} mix_t;

/* Loads B and its pseudo-inverse from the generated tables. Returns 0 (a singular B B^T fails
 * the build instead). */
int mix_init(mix_t *x, float t_max_n);

/* Sets T_max and what the step derives from it (its square, the motors' us per N). */
void mix_set_tmax(mix_t *x, float t_max_n);

/* The frame table (for tests and telemetry). */
void mix_frame(uint8_t i, mix_unit_t *u);

/* Wrench -> unit forces -> pulses (servo0..3, motor0..3, us). Non-finite wrench parts are
 * taken as 0. */
void mix_update(mix_t *x, const float wrench[MIX_AXES], uint16_t pulse_us[2u * MIX_UNITS]);

/* Neutral outputs: motors stopped, servos where they are. */
void mix_neutral(mix_t *x, uint16_t pulse_us[2u * MIX_UNITS]);

#endif /* SUR_MIX_H */
