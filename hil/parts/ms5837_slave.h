/*
 * ms5837_slave.h - an MS5837-30BA as a TWI slave, for the simulator (the native port's TWI
 * and the simavr runner's TWI bus): address 0x76, reset 0x1E (busy 2.8 ms after), PROM
 * 0xA0 + 2i, D1 0x40..0x4A / D2 0x50..0x5A with the OSR's conversion time, ADC read 0x00
 * (24 bits MSB first; 0 when read before the conversion ended, or read twice). The world
 * model sets the raw D1, D2 a conversion returns. Pure C99, caller-owned state.
 */
#ifndef SUR_MS5837_SLAVE_H
#define SUR_MS5837_SLAVE_H

#include <stdbool.h>
#include <stdint.h>

#define MS5837_SLAVE_ADDR 0x76u

typedef struct {
    uint16_t prom[8];
    uint32_t d1, d2;        /* what the next conversions give */
    bool present;           /* false: NACKs everything (a failed or missing sensor) */
    uint8_t cmd;            /* last command byte written */
    uint64_t busy_until_us; /* conversion or reset in progress until then */
    uint32_t adc;           /* result of the last finished conversion */
    bool adc_valid;         /* ... not yet read */
    uint8_t conv;           /* 1: D1, 2: D2 being converted */
    uint8_t out[3];         /* bytes being read */
    uint8_t n_out, i_out;
} ms5837_slave_t;

void ms5837_slave_init(ms5837_slave_t *s, const uint16_t prom[8]);
void ms5837_slave_set_raw(ms5837_slave_t *s, uint32_t d1, uint32_t d2);
void ms5837_slave_set_present(ms5837_slave_t *s, bool present);

/* A START (or repeated START) with the 7-bit address; true: ACK. */
bool ms5837_slave_start(ms5837_slave_t *s, uint8_t addr7, bool read, uint64_t now_us);
/* A byte written by the master; true: ACK. */
bool ms5837_slave_write(ms5837_slave_t *s, uint8_t byte, uint64_t now_us);
/* The next byte read by the master. */
uint8_t ms5837_slave_read(ms5837_slave_t *s, uint64_t now_us);
void ms5837_slave_stop(ms5837_slave_t *s);

#endif
