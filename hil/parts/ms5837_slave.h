/* TE MS5837-30BA as an I2C slave, for the simulator (simavr's TWI and the native port).
 *
 * Pure C99, no simavr or Python: the caller owns the struct and tells the slave the bus events
 * with the simulated time in microseconds. The behaviour is the real part's (datasheet, and
 * ../../../shared/SENSORS.md):
 *   - 7-bit address 0x76; any other address, or a part set not present, is not acknowledged;
 *   - 0x1E reset: the PROM reloads, the part is busy (NACKs its address) for 2.8 ms;
 *   - 0xA0 + 2i (i = 0..7): PROM word i, read as 2 bytes MSB first;
 *   - 0x40/42/44/46/48/4A: D1 (pressure) conversion at OSR 256..8192, 0x50..0x5A: D2
 *     (temperature); the conversion takes the datasheet's maximum time for the OSR
 *     (0.60, 1.17, 2.28, 4.54, 9.04, 18.08 ms); the raw value is the one set (set_raw) when
 *     the conversion started;
 *   - 0x00 ADC read: the next read transfer returns 24 bits MSB first; 0 when the conversion
 *     had not ended at the time of the 0x00 command, or when this result was read already;
 *   - reading past the prepared bytes, or with nothing prepared, returns 0x00;
 *   - any other command byte is acknowledged and ignored.
 * Functions that return bool return the ACK (true) or NACK (false) the part would drive.
 *
 * Hooking it to simavr's TWI (as simavr's examples/parts/i2c_eeprom.c does), in the handler of
 * the AVR's TWI_IRQ_OUTPUT with v = avr_twi_msg_irq_t and addr8 = v.u.twi.addr (7-bit address
 * << 1 | R/W), now_us from the cycle count:
 *   if (msg & TWI_COND_STOP)  ms5837_slave_stop(s);
 *   if (msg & TWI_COND_START) if (ms5837_slave_start(s, addr8 >> 1, addr8 & 1, now_us))
 *                                 raise TWI_IRQ_INPUT avr_twi_irq_msg(TWI_COND_ACK, addr8, 1);
 *   if (msg & TWI_COND_WRITE) if (ms5837_slave_write(s, v.u.twi.data, now_us))
 *                                 raise TWI_IRQ_INPUT avr_twi_irq_msg(TWI_COND_ACK, addr8, 1);
 *   if (msg & TWI_COND_READ)  raise TWI_IRQ_INPUT avr_twi_irq_msg(TWI_COND_READ, addr8,
 *                                 ms5837_slave_read(s, now_us));
 * (check "addressed" first as the example's `selected`: a START to another address leaves
 * the part unaddressed, and it then ACKs nothing.) The native port calls the same four
 * functions from its TWI HAL.
 */
#ifndef MS5837_SLAVE_H
#define MS5837_SLAVE_H

#include <stdbool.h>
#include <stdint.h>

#define MS5837_SLAVE_ADDR7 0x76u
#define MS5837_RESET_US 2800u

typedef struct {
    uint16_t prom[8];
    uint32_t d1, d2;           /* raw values the next conversions return (24 bit) */
    bool present;
    bool in_write;             /* a write transfer is going: the next byte is a command */
    bool addressed;            /* a transfer to us is going */
    uint64_t busy_until_us;    /* reset reload in progress until then */
    uint8_t conv_kind;         /* 0 none, 1 D1, 2 D2 */
    uint32_t conv_value;
    uint64_t conv_done_us;
    bool result_valid;         /* a finished conversion result not yet read */
    uint8_t out[3];            /* bytes prepared for the next read transfer */
    uint8_t out_len, out_pos;
} ms5837_slave_t;

/* Power-on: the given PROM (words 0..7, word 0 with its CRC), raw values 0, present. */
void ms5837_slave_init(ms5837_slave_t *s, const uint16_t prom[8]);
/* The raw D1 (pressure) and D2 (temperature) the next conversions will return. */
void ms5837_slave_set_raw(ms5837_slave_t *s, uint32_t d1, uint32_t d2);
/* A part that is not present (or failed) acknowledges nothing. */
void ms5837_slave_set_present(ms5837_slave_t *s, bool present);
/* START (or repeated START) with the address byte: ACK when it is us and we can answer. */
bool ms5837_slave_start(ms5837_slave_t *s, uint8_t addr7, bool read, uint64_t now_us);
/* A byte written by the master after our address: ACK? */
bool ms5837_slave_write(ms5837_slave_t *s, uint8_t byte, uint64_t now_us);
/* The next byte of a read transfer. */
uint8_t ms5837_slave_read(ms5837_slave_t *s, uint64_t now_us);
/* STOP: the transfer ends. */
void ms5837_slave_stop(ms5837_slave_t *s);
/* Power-on as a part from the factory that the datasheet describes: its calibration words
 * C1..C6 with the CRC-4 in word 0 (version 0x0C), and its example reading as the raw D1,
 * D2 (until the world model sets its own). The simulator's default sensor. */
void ms5837_slave_init_datasheet(ms5837_slave_t *s);

/* The conversion time of an OSR index 0..5 (256..8192), us. */
uint32_t ms5837_slave_conversion_us(uint8_t osr_index);

#endif
