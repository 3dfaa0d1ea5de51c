/*
 * ms5837.h - the TE MS5837-30BA pressure sensor on TWI, non-blocking (SENSORS.md).
 *
 * At start: reset (0x1E, then 20 ms), the seven PROM words with their CRC-4. Then, for ever:
 * D1 (pressure) conversion at OSR 4096 (0x48, at most 9.04 ms), ADC read (0x00), D2
 * (temperature, 0x58), ADC read: a compensated pressure every ~21 ms, driven by
 * ms5837_poll on every wake (one TWI transaction at a time; nothing blocks). First- and
 * second-order compensation in integers with floor divisions (the datasheet's example
 * gives TEMP 1981, P 39998). The surface pressure is the mean of the first
 * MS5837_SURFACE_SAMPLES readings after boot (the robot starts at the surface), and depth
 * is (P - P_surface) / (rho g) with the fluid density a parameter.
 * A sensor that NACKs, returns 0 (read before the conversion ended) or fails the PROM CRC
 * MS5837_FAIL_LIMIT times in a row is failed; it keeps being retried from the reset.
 */
#ifndef SUR_MS5837_H
#define SUR_MS5837_H

#include <stdbool.h>
#include <stdint.h>

#define MS5837_ADDR 0x76u
#define MS5837_SURFACE_SAMPLES 8u
#define MS5837_FAIL_LIMIT 3u

typedef enum {
    MS_RESET = 0, MS_RESET_WAIT, MS_PROM, MS_CONV_D1, MS_WAIT_D1, MS_READ_D1, MS_CONV_D2, MS_WAIT_D2, MS_READ_D2,
} ms5837_state_t;

typedef struct {
    uint16_t prom[8];
    uint32_t d1;
    ms5837_state_t state;
    uint8_t prom_i;
    bool in_flight;       /* a TWI transaction of ours is running */
    uint32_t t_ms;        /* when the current wait began */
    uint8_t fails;        /* consecutive failures */
    bool failed;
    bool valid;           /* a reading exists */
    int32_t temp_c100;    /* last temperature, 0.01 degC */
    int32_t p_mbar10;     /* last pressure, 0.1 mbar (10 Pa) */
    uint32_t t_read_ms;   /* when it was taken */
    uint16_t readings;
    float p_surface_pa;   /* mean of the first MS5837_SURFACE_SAMPLES */
    float p_sum_pa;
} ms5837_t;

void ms5837_init(ms5837_t *s, uint32_t now_ms);

/* Advances the driver; true when a new reading came in (temp_c100, p_mbar10). */
bool ms5837_poll(ms5837_t *s, uint32_t now_ms);

/* Depth of the sensor below the surface, m (0 until the surface pressure is known). */
float ms5837_depth_m(const ms5837_t *s, float rho_kgm3);

/* True once the surface pressure is known and the sensor is not failed. */
bool ms5837_ready(const ms5837_t *s);

/* PROM CRC-4 (word 0 bits 15..12) of the 8 words: the datasheet's algorithm. */
uint8_t ms5837_crc4(const uint16_t prom[8]);

/* The datasheet's compensation (first and second order), floor divisions. */
void ms5837_compensate(const uint16_t prom[8], uint32_t d1, uint32_t d2, int32_t *temp_c100, int32_t *p_mbar10);

#endif /* SUR_MS5837_H */
