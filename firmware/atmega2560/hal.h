/*
 * hal.h - the one contract between the portable core and a port.
 *
 * The core (core/) calls only these functions; the AVR port (port/avr/) implements them on
 * the ATmega2560's registers and interrupts, the native port (port/native/) on memory that
 * the HIL drives. Every function is non-blocking unless its comment says otherwise.
 * Nothing here is called from interrupt context by the core.
 */
#ifndef SUR_HAL_H
#define SUR_HAL_H

#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

/* Constant data the core reads in place: program memory on the AVR (GCC's __flash named
 * address space, gnu99), ordinary const data elsewhere. Reads through such a pointer are
 * plain C; only the pointer type carries the qualifier. */
#if defined(__AVR__) && defined(__FLASH)
#define SUR_FLASH __flash
#else
#define SUR_FLASH
#endif

/* A string literal kept in flash where SUR_FLASH is (messages such as STATUSTEXT texts do not
 * belong in the 8 KB of RAM). A GCC statement expression; reads through the pointer are plain C. */
#define SUR_FSTR(s) (__extension__({ static const SUR_FLASH char sur_fstr_[] = (s); &sur_fstr_[0]; }))

/* Result codes: non-negative is success, negated codes from this enum are failures. */
enum {
    HAL_OK = 0,
    HAL_ENOSPC = 1,  /* a queue has no room for the whole request: nothing was queued */
    HAL_EINVAL = 2,  /* argument out of range: nothing was done */
};

/* ---- UARTs (8N1). Numbers are the ATmega2560 USART numbers. ---- */
enum {
    HAL_UART_HOST = 0,   /* USART0: host / ground station, MAVLink 2 */
    HAL_UART_CAMERA = 1, /* USART1: OpenMV camera, MAVLink 2 */
    HAL_UART_IMU = 2,    /* USART2: JY901 IMU, its 0x55 packets */
    HAL_UART_COUNT = 3,
};

/* Line rates at boot. The host link's 115200 is 2.1 % fast from 16 MHz, as is the Mega's
 * USB bridge, clocked from the same crystal. The camera and the IMU send at exact rates, so
 * their links run at rates 16 MHz makes within 1 %: 250000 exactly, 38400 (+0.16 %). */
#define HAL_BAUD_HOST 115200UL
#define HAL_BAUD_CAMERA 250000UL
#define HAL_BAUD_IMU 38400UL

/* Sets the nominal line rate of uart (2400..1000000); bytes in flight may be garbled.
 * HAL_OK or -HAL_EINVAL. */
int hal_uart_set_baud(uint8_t uart, uint32_t baud);

/* The rate the USART really runs at (from its divider), baud. */
uint32_t hal_uart_baud(uint8_t uart);

/* Moves up to max received bytes into buf; returns how many (0 when none are waiting). */
size_t hal_uart_read(uint8_t uart, uint8_t *buf, size_t max);

/* Queues n bytes for transmission, all or nothing: returns n, or 0 when the TX queue lacks
 * room for all of them (then nothing is queued). */
size_t hal_uart_write(uint8_t uart, const uint8_t *buf, size_t n);

/* Free bytes in the TX queue right now. */
size_t hal_uart_tx_free(uint8_t uart);

/* Received bytes lost since boot (RX queue full or hardware overrun / framing error). */
uint16_t hal_uart_rx_lost(uint8_t uart);

/* ---- Time ---- */

/* Milliseconds since boot; wraps after 2^32 ms (49.7 days) on every port: compare with
 * unsigned differences. */
uint32_t hal_millis(void);

/* ---- EEPROM (4 KiB on the ATmega2560). ---- */
#define HAL_EEPROM_SIZE 4096u

/* Reads n bytes at addr into dst. Bytes still in the write queue read as their old value;
 * the core never reads a region it has writes queued for. Blocks only while the byte being
 * programmed right now completes (at most one 3.4 ms byte time on the AVR). Out-of-range
 * addresses read as 0xFF. */
void hal_eeprom_read(uint16_t addr, void *dst, uint16_t n);

/* Queues n bytes to be programmed at addr, in order, after everything queued before.
 * All or nothing: HAL_OK, -HAL_ENOSPC when the queue lacks room for all n, -HAL_EINVAL when
 * the range leaves the EEPROM. The port programs them in the background (interrupt-driven:
 * 3.4 ms a byte on the real part), so a reset may cut the queue at any byte. */
int hal_eeprom_write(uint16_t addr, const void *src, uint16_t n);

/* Bytes the queue can take now, and bytes queued and not yet programmed. */
uint16_t hal_eeprom_write_free(void);
uint16_t hal_eeprom_pending(void);

/* ---- TWI (I2C) master, interrupt-driven, one transaction at a time ---- */
#define HAL_TWI_MAX 4u /* bytes a transaction writes or reads at most */
enum {
    HAL_TWI_IDLE = 0, /* nothing started since the last result was taken */
    HAL_TWI_BUSY = 1, /* in progress */
    HAL_TWI_DONE = 2, /* finished: rx holds the bytes read */
    HAL_TWI_NACK = 3, /* the slave did not acknowledge (absent, or busy) */
};

/* Starts a transaction with the 7-bit address: writes ntx bytes of tx (copied), then, with a
 * repeated start when ntx > 0, reads nrx bytes (ACK on all but the last), then STOP.
 * HAL_OK; -HAL_EINVAL for more than HAL_TWI_MAX bytes; -HAL_ENOSPC while one is running. */
int hal_twi_start(uint8_t addr7, const uint8_t *tx, uint8_t ntx, uint8_t nrx);

/* The state of the transaction (HAL_TWI_*); on DONE copies its nrx bytes into rx. DONE
 * and NACK are reported once, then the state is IDLE again. */
uint8_t hal_twi_poll(uint8_t *rx);

/* ---- Actuator pulses: 50 Hz, 1 us resolution ---- */
enum {
    HAL_PWM_SERVO0 = 0, /* servos 0..3: the nozzles of water-jets 0..3 */
    HAL_PWM_MOTOR0 = 4, /* motors 0..3: their ESCs */
    HAL_PWM_COUNT = 8,
};

/* Sets the pulse widths (us, clipped to 500..2500; 0 = no pulse); they take effect at the
 * start of the next 20 ms period, all together. */
void hal_pwm_write(const uint16_t pulse_us[HAL_PWM_COUNT]);

/* ---- System ---- */

/* Reset cause bits as in the AVR's MCUSR: 1 power-on, 2 external, 4 brown-out, 8 watchdog. */
uint8_t hal_reset_cause(void);

/* Asks the port to reset the CPU once the host TX queue has drained (the AVR lets the
 * watchdog bite). Returns; the reset happens later from the port's main loop. */
void hal_request_reset(void);

/* True when the key-clear jumper is fitted (read once, at boot: the core then removes the
 * MAVLink signing key, sign.h). AVR: pin D53 (PB0) with its pull-up, jumpered to the GND
 * pin beside it. */
bool hal_key_jumper(void);

/* Stack bytes never touched since boot (paint high-water); 0 where not measured. */
uint16_t hal_stack_free(void);

/* A marker for cycle measurements: the AVR port writes it to GPIOR0 (the simulator records
 * every write with its cycle; the port itself writes 1/2 around each step, 3/4 around each
 * app_poll); elsewhere it does nothing. */
#define HAL_TRACE_AVOID_BEGIN 5u
#define HAL_TRACE_AVOID_END 6u
void hal_trace(uint8_t mark);

/* CPU use over the last completed second: busy time per mille and the longest core step in
 * CPU cycles (0 where not measured). */
void hal_cpu_load(uint16_t *busy_permille, uint32_t *step_cycles_max);

#endif /* SUR_HAL_H */
