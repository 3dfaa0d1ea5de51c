/*
 * native.h - the native port: the core on a PC, in simulated time, for the HIL.
 *
 * The port stands in for the ATmega2560's peripherals: each UART has a wire on each side
 * that moves one byte per 10 bit times (at the rate the firmware's divider makes from
 * 16 MHz; the inbound wire at its sender's rate when set), into and out of RX/TX rings of
 * the AVR port's sizes; the EEPROM programs its write queue at 3.4 ms a byte; the 50 Hz timer
 * calls app_tick. Time moves only in native_run_us. One robot per process (the port's
 * state is the hardware's, static). These declarations are also the cffi cdef.
 */
#ifndef SUR_NATIVE_H
#define SUR_NATIVE_H

#include <stddef.h>
#include <stdint.h>

/* Power on: EEPROM erased to 0xFF when erase is non-zero, kept otherwise; RAM, queues and
 * wires cleared; time restarts at 0; app_init runs. */
void native_power_on(int erase);

/* A reset (cause: the MCUSR bits, 8 for the watchdog): like power_on(0) but the cause is
 * reported and the EEPROM write queue is lost mid-way, as on the real part. */
void native_reset(uint8_t cause);

/* Runs the firmware for us microseconds of simulated time. */
void native_run_us(uint32_t us);

/* Bytes put on the wire into uart (host -> robot); returns how many the wire took
 * (its buffer holds 16 KiB). */
size_t native_feed(uint8_t uart, const uint8_t *buf, size_t n);

/* The same with a framing-error flag per byte (fe[i] != 0: the stop bit read low; the byte
 * is delivered and counted lost, as the AVR port's RX interrupt does); fe may be NULL. */
size_t native_feed_fe(uint8_t uart, const uint8_t *buf, const uint8_t *fe, size_t n);

/* Bytes the robot has sent on uart since the last call, up to max. */
size_t native_take(uint8_t uart, uint8_t *buf, size_t max);

/* Simulated time since power on, microseconds. */
uint64_t native_time_us(void);

/* Resets the firmware has requested and the port performed (watchdog). */
uint32_t native_resets(void);

/* The EEPROM image (4096 bytes), and EEPROM bytes queued but not yet programmed. */
void native_eeprom_get(uint8_t *out);
void native_eeprom_set(const uint8_t *in);
uint16_t native_eeprom_pending(void);

/* RX bytes lost on uart (ring full) since boot. */
uint16_t native_rx_lost(uint8_t uart);

/* Harness: the main loop hangs (the core is not called any more); the watchdog model resets
 * the firmware 128 ms after its last pass, with reset cause 8. */
void native_hang(void);

/* The actuator pulses the firmware sets (servo 0..3, motor 0..3), us; 0: no pulse. */
void native_pwm(uint16_t out[8]);

/* The MS5837 on the TWI bus: the raw D1, D2 its next conversions give, and whether it
 * answers at all (present 0: NACKs, a failed sensor). Its PROM, when not the datasheet's. */
void native_ms5837(uint32_t d1, uint32_t d2, int present);
void native_ms5837_prom(const uint16_t prom[8]);

/* Harness: hal_millis reads ms now (and counts on from there), to test the 2^32 wrap. */
void native_set_millis(uint32_t ms);

/* The rate uart runs at (what the firmware's divider makes from 16 MHz), baud. */
uint32_t native_uart_baud(uint8_t uart);

/* The rate of the sender on uart's inbound wire (its byte time); 0: the same as ours.
 * Garbling by a rate mismatch is the caller's (hil/link/uart_line.py). */
void native_wire_baud(uint8_t uart, uint32_t baud);

/* Harness: the power fails when the EEPROM byte after_bytes bytes from now is being
 * programmed (0: the next one; -1: never): that byte is kept (NATIVE_TEAR_NONE), left
 * erased (NATIVE_TEAR_ERASED, 0xFF) or half programmed (NATIVE_TEAR_HALF, low nibble
 * still erased); the rest of the queue is lost and the firmware powers on again. */
enum { NATIVE_TEAR_NONE = 0, NATIVE_TEAR_ERASED = 1, NATIVE_TEAR_HALF = 2 };
void native_eeprom_cut(int32_t after_bytes, int mode);

/* Harness: the key-clear jumper (hal_key_jumper) fitted or not; the firmware reads it at its
 * next reset. Kept across resets; native_power_on takes it off. */
void native_key_jumper(int fitted);

/* Harness (the fuzzers): whether a byte leaving a transmit ring wakes the main loop (1, the
 * default: the loop sees room as the AVR's busy loop would) or only the ring running empty
 * (0: far fewer passes; frames are queued later, the wire's bytes are the same). */
void native_tx_wake(int every_byte);

/* Harness (the MS5837 fuzzer): the TWI bus answers from a script instead of the MS5837 model.
 * Per transaction one byte: bit 0 set, the address is not acknowledged (NACK); otherwise the
 * bytes read come next from the script. An exhausted script NACKs everything; n = 0 (or
 * native_power_on) goes back to the model. The script is the caller's until then. */
void native_twi_script(const uint8_t *script, size_t n);
size_t native_twi_script_left(void); /* bytes of the script not used yet */

#endif /* SUR_NATIVE_H */
