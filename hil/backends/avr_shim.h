/* avr_shim.h: a small C layer over simavr 1.6 that runs an ATmega2560 image
 * cycle-true and exchanges its UART bytes, EEPROM and marker writes with a host.
 *
 * One avrs_t owns one simulated core. All functions are thread-safe: any call
 * that touches the core waits until the run loop reaches its next housekeeping
 * point (every AVRS_POLL_CYCLES simulated cycles, or a pacing sleep), so a
 * Python thread can run avrs_run() in the background while another thread
 * feeds, takes, resets or reads EEPROM. Errors are negative return values
 * (-1 unless stated); avrs_error() holds the last message.
 *
 * This header is also the cffi cdef (hil/avr_build.py drops the preprocessor
 * lines), so it holds only plain declarations.
 */
#ifndef AVR_SHIM_H
#define AVR_SHIM_H

#include <stdint.h>

typedef struct avrs avrs_t;

/* Sizes and intervals. */
enum {
    AVRS_UARTS = 4,
    AVRS_POLL_CYCLES = 2000,     /* housekeeping: RX top-up, pty, pacing, stop */
    AVRS_RXQ_MAX = 1 << 20,      /* bytes queued per UART for RX */
    AVRS_TXQ_MAX = 1 << 24,      /* output bytes kept per UART until taken */
    AVRS_MARK_MAX = 1 << 16,     /* GPIOR0 records kept */
    AVRS_LOG_MAX = 1 << 14,      /* simavr log characters kept */
};

/* Results of avrs_run(). */
enum {
    AVRS_RUN_DONE = 0,      /* ran the requested cycles */
    AVRS_RUN_STOPPED = 1,   /* avrs_stop() was called */
    AVRS_RUN_HALTED = 2,    /* the core stopped: sleep with interrupts off, or crashed */
};

/* Loads an ELF image. mmcu_default is used when the image has no .mmcu
 * section (NULL: "atmega2560"); freq_default likewise (0: 16 MHz).
 * Returns NULL on failure and writes a message into err (errlen bytes). */
avrs_t *avrs_new(const char *elf_path, const char *mmcu_default,
                 uint32_t freq_default, int log_level, char *err, int errlen);
void avrs_free(avrs_t *s);

const char *avrs_mmcu(avrs_t *s);
uint32_t avrs_frequency(avrs_t *s);
uint64_t avrs_cycle(avrs_t *s);
uint32_t avrs_pc(avrs_t *s);
/* simavr cpu state (cpu_Running = 2, cpu_Sleeping = 3, cpu_Done = 6, cpu_Crashed = 7). */
int avrs_state(avrs_t *s);
/* Number of resets so far (avrs_reset and watchdog). */
uint32_t avrs_reset_count(avrs_t *s);

/* Runs n cycles: returns at the first instruction boundary at or after the
 * deadline (a running core finishes its instruction, <= 4 cycles over; a
 * sleeping one wakes for the deadline timer and simavr counts one more cycle).
 * pace > 0 paces simulated time to pace x the wall clock; pace <= 0 runs as
 * fast as possible.
 * Returns AVRS_RUN_*. */
int avrs_run(avrs_t *s, uint64_t n, double pace);
/* Makes a running avrs_run() return AVRS_RUN_STOPPED at its next
 * housekeeping point (within AVRS_POLL_CYCLES). A stop requested while no run
 * is going is forgotten: avrs_run clears the request when it starts. */
void avrs_stop(avrs_t *s);

/* avr_reset(): core and peripherals reset, EEPROM and cycle counter kept,
 * queued RX bytes kept (they arrive once the firmware enables RXEN again). */
void avrs_reset(avrs_t *s);

/* UART i (0..3). feed queues bytes for RX (returns n, or -1 if the queue is
 * full: it holds AVRS_RXQ_MAX bytes); bytes enter simavr's 63-byte FIFO while it
 * has room and the receiver is enabled. take copies up to max bytes of output
 * collected since the last take and returns the count. */
int avrs_feed(avrs_t *s, int uart, const uint8_t *data, int n);
int avrs_rx_pending(avrs_t *s, int uart);
int avrs_take(avrs_t *s, int uart, uint8_t *buf, int max);
/* Output bytes dropped because nobody took them (buffer cap AVRS_TXQ_MAX). */
uint64_t avrs_tx_dropped(avrs_t *s, int uart);

/* Bridges UART i to a new pty (raw mode); its output then goes to the pty,
 * not to avrs_take. Writes the slave path into name. Returns 0 or -1. */
int avrs_open_pty(avrs_t *s, int uart, char *name, int namelen);

/* EEPROM image access (whole bytes, offset + n <= avrs_eeprom_size). */
int avrs_eeprom_size(avrs_t *s);
int avrs_eeprom_read(avrs_t *s, uint8_t *buf, int offset, int n);
int avrs_eeprom_write(avrs_t *s, const uint8_t *buf, int offset, int n);

/* Data space (registers, I/O, SRAM) read, addr + n <= ramend + 1. */
int avrs_read_ram(avrs_t *s, uint32_t addr, uint8_t *buf, int n);
int avrs_ramend(avrs_t *s);
/* Data space write, for harness-side measurement aids such as painting the
 * stack region before boot. Not a register write: no I/O callbacks fire. */
int avrs_write_ram(avrs_t *s, uint32_t addr, const uint8_t *buf, int n);
/* 1 if the image had a simavr .mmcu section (MCU name and clock). */
/* The actuator pulses on port A, PA0..PA7 (servo 0..3, motor 0..3): the width of each pin's
 * last complete pulse, us; 0 when it had none in the last 40 ms. Returns how many. */
#define AVRS_PWM_PINS 8
int avrs_pwm(avrs_t *s, double *out_us, int n);

/* The MS5837 on the TWI bus (hil/parts/ms5837_slave.c): raw D1, D2 of its next conversions
 * and whether it answers at all. */
void avrs_ms5837(avrs_t *s, uint32_t d1, uint32_t d2, int present);

/* Harness: writes 2 bytes of program memory at addr until the next reset, which restores
 * them (a transient hang that the watchdog ends). */
int avrs_patch_until_reset(avrs_t *s, uint32_t addr, const uint8_t *buf);

/* Harness: on every reset, MCUSR reads 0 when the application starts, as after the Mega's
 * bootloader (which reads and clears it). */
void avrs_set_bootloader_clears_mcusr(avrs_t *s, int on);

/* Harness: the key-clear jumper (PB0 = D53 to GND) fitted or not; the firmware reads it at
 * boot. Kept across resets; not fitted at start. */
void avrs_key_jumper(avrs_t *s, int fitted);

/* Harness: overwrites program memory at byte address addr (e.g. to inject a hang). */
int avrs_write_flash(avrs_t *s, uint32_t addr, const uint8_t *buf, int n);

int avrs_has_mmcu_section(avrs_t *s);

/* GPIOR0 (data address 0x3E) write log: copies up to max (cycle, value)
 * records, oldest first, removes them and returns the count. The log holds
 * AVRS_MARK_MAX records; older ones are overwritten (avrs_marks_lost counts). */
int avrs_markers(avrs_t *s, uint64_t *cycles, uint8_t *values, int max);
uint64_t avrs_marks_lost(avrs_t *s);

/* simavr log messages collected since the last call (up to max-1 chars,
 * NUL terminated); returns the length. */
int avrs_log(avrs_t *s, char *buf, int max);

#endif
