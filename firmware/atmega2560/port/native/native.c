/* native.c - the native port (native.h) implementing the HAL (hal.h). */
#include "native.h"
#include "app.h"
#include "hal.h"
#include "ms5837_slave.h"

#include <string.h>

#define F_CPU_HZ 16000000u     /* the ATmega2560's crystal: line rates come from its dividers */
#define EE_BYTE_NS 3400000u    /* ATmega2560 datasheet: 3.4 ms per EEPROM byte */
#define TICK_NS (1000000000u / APP_TICK_HZ)
#define WIRE_LEN 16384u
#define EE_QLEN 64u

typedef struct {
    uint8_t *buf;
    uint32_t size, head, tail; /* head - tail bytes used; size a power of two */
} fifo_t;

static uint32_t fifo_used(const fifo_t *f) { return f->head - f->tail; }
static uint32_t fifo_free(const fifo_t *f) { return f->size - fifo_used(f); }
static void fifo_put(fifo_t *f, uint8_t c) { f->buf[f->head++ & (f->size - 1u)] = c; }
static uint8_t fifo_get(fifo_t *f) { return f->buf[f->tail++ & (f->size - 1u)]; }

typedef struct {
    fifo_t wire_in, rx, tx, wire_out;
    uint64_t rx_due_ns, tx_due_ns; /* when the byte on the wire completes */
    uint32_t ubrr;                 /* the divider, U2X mode, as the AVR port sets it */
    uint32_t wire_baud;            /* the sender's rate on wire_in (0: the same as ours) */
    uint64_t rx_byte_ns, tx_byte_ns; /* a byte's time on each wire (uart_timing) */
    uint16_t lost;
} nuart_t;

static uint8_t win[HAL_UART_COUNT][WIRE_LEN], wout[HAL_UART_COUNT][WIRE_LEN];
static uint8_t win_fe[HAL_UART_COUNT][WIRE_LEN]; /* framing error of the byte at the same place */
static uint8_t rxb0[128], txb0[256], rxb1[128], txb1[128], rxb2[64], txb2[16]; /* the AVR port's sizes */
static nuart_t uarts[HAL_UART_COUNT];

static uint8_t eeprom[HAL_EEPROM_SIZE];
static int key_jumper; /* harness: the key-clear jumper, read by the firmware at boot */
static uint16_t eq_addr[EE_QLEN];
static uint8_t eq_data[EE_QLEN];
static uint32_t eq_head, eq_tail;
static uint64_t ee_due_ns; /* when the byte being programmed completes; 0: idle */

static app_t app;
static uint64_t now_ns, tick_due_ns;

/* Actuator pulses as the firmware last set them (hal_pwm_write), and the TWI bus with the
 * MS5837 on it (hil/parts/ms5837_slave.c): a transaction takes 9 bit times a byte at
 * 100 kHz and happens, byte by byte, when it completes. */
#define TWI_BYTE_NS 90000u
static uint16_t pwm_us[HAL_PWM_COUNT];
static ms5837_slave_t baro;
static struct {
    uint8_t addr, tx[HAL_TWI_MAX], ntx, nrx, rx[HAL_TWI_MAX];
    uint8_t result;
    uint64_t due_ns; /* 0: none in flight */
} twi;
static uint32_t millis_offset; /* harness: where hal_millis starts after a boot */
static int tx_wake_every = 1;  /* harness: a byte leaving a tx ring wakes the loop */
static const uint8_t *twi_script; /* harness: TWI answers from here instead of the model */
static size_t twi_script_n;
/* The watchdog as the AVR port arms it (64 ms, interrupt-and-reset: a hang resets after two
 * time-outs): the loop feeds it on every pass; a hung loop (native_hang) does not. */
#define WDT_RESET_NS 128000000ull
static int hung;
static uint64_t wdt_fed_ns;
static int32_t ee_cut_after = -1; /* harness: power fails as this many more bytes complete */
static int ee_cut_mode;

static uint32_t ubrr_for(uint32_t baud) { return (F_CPU_HZ + 4u * baud) / (8u * baud) - 1u; }

/* 10 bit times at the rate the divider makes. */
static uint64_t byte_ns(uint32_t baud) { return 10000000000ULL / (baud ? baud : 1u); }
/* The byte times from the divider and the sender's rate, once per change (not per event). */
static void uart_timing(nuart_t *u)
{
    const uint32_t ours = F_CPU_HZ / (8u * (u->ubrr + 1u));
    u->tx_byte_ns = byte_ns(ours);
    u->rx_byte_ns = byte_ns(u->wire_baud ? u->wire_baud : ours);
}

static uint8_t reset_cause;
static int reset_requested;
static uint32_t resets;

/* Clears what a reset clears: the MCU side (rings, EEPROM queue). The wires are outside
 * the MCU: bytes in flight still arrive, bytes sent are still on their way to the host. */
static void hw_clear(int wires)
{
    static uint8_t *const rxs[HAL_UART_COUNT] = {rxb0, rxb1, rxb2};
    static uint8_t *const txs[HAL_UART_COUNT] = {txb0, txb1, txb2};
    static const uint32_t rxn[HAL_UART_COUNT] = {sizeof rxb0, sizeof rxb1, sizeof rxb2};
    static const uint32_t txn[HAL_UART_COUNT] = {sizeof txb0, sizeof txb1, sizeof txb2};
    for (int i = 0; i < HAL_UART_COUNT; i++) {
        /* Ring capacity is size - 1 on the AVR; keep the same usable room. */
        nuart_t *u = &uarts[i];
        if (wires) {
            u->wire_in = (fifo_t){win[i], WIRE_LEN, 0, 0};
            u->wire_out = (fifo_t){wout[i], WIRE_LEN, 0, 0};
            u->rx_due_ns = 0;
        }
        u->rx = (fifo_t){rxs[i], rxn[i], 0, 0};
        u->tx = (fifo_t){txs[i], txn[i], 0, 0};
        static const uint32_t boot_baud[HAL_UART_COUNT] = {HAL_BAUD_HOST, HAL_BAUD_CAMERA, HAL_BAUD_IMU};
        u->ubrr = ubrr_for(boot_baud[i]);
        uart_timing(u);
        u->tx_due_ns = 0;
        u->lost = 0;
    }
    eq_head = eq_tail = 0;
    ee_due_ns = 0;
    reset_requested = 0;
    memset(pwm_us, 0, sizeof pwm_us); /* the timers stop: no pulses until the firmware sets them */
    twi.due_ns = 0;
    twi.result = HAL_TWI_IDLE;
}

static uint64_t boot_ns; /* when the firmware last started */

static void boot(uint8_t cause, int wires)
{
    hw_clear(wires);
    millis_offset = 0;
    hung = 0;
    wdt_fed_ns = now_ns;
    boot_ns = now_ns;
    tick_due_ns = now_ns + TICK_NS;
    reset_cause = cause;
    app_init(&app);
}

void native_power_on(int erase)
{
    if (erase) {
        memset(eeprom, 0xFF, sizeof eeprom);
    }
    ms5837_slave_init_datasheet(&baro);
    key_jumper = 0; /* a new robot: no jumper */
    tx_wake_every = 1;
    twi_script = NULL;
    twi_script_n = 0;
    resets = 0;
    now_ns = 0;
    boot(1u, 1);
}

void native_reset(uint8_t cause)
{
    boot(cause, 0); /* time goes on for the observer; the firmware's millis restart */
}

/* ---- HAL ---- */

size_t hal_uart_read(uint8_t uart, uint8_t *buf, size_t max)
{
    if (uart >= HAL_UART_COUNT) {
        return 0;
    }
    size_t n = 0;
    while (n < max && fifo_used(&uarts[uart].rx)) {
        buf[n++] = fifo_get(&uarts[uart].rx);
    }
    return n;
}

size_t hal_uart_write(uint8_t uart, const uint8_t *buf, size_t n)
{
    if (uart >= HAL_UART_COUNT || n > hal_uart_tx_free(uart)) {
        return 0;
    }
    for (size_t i = 0; i < n; i++) {
        fifo_put(&uarts[uart].tx, buf[i]);
    }
    return n;
}

size_t hal_uart_tx_free(uint8_t uart)
{
    return uart < HAL_UART_COUNT ? fifo_free(&uarts[uart].tx) - 1u : 0;
}

uint16_t hal_uart_rx_lost(uint8_t uart)
{
    return uart < HAL_UART_COUNT ? uarts[uart].lost : 0;
}

uint32_t hal_millis(void)
{
    return (uint32_t)((now_ns - boot_ns) / 1000000u) + millis_offset;
}

int hal_uart_set_baud(uint8_t uart, uint32_t baud)
{
    if (uart >= HAL_UART_COUNT || baud < 2400u || baud > 1000000u) {
        return -HAL_EINVAL;
    }
    uarts[uart].ubrr = ubrr_for(baud);
    uart_timing(&uarts[uart]);
    return HAL_OK;
}

uint32_t hal_uart_baud(uint8_t uart)
{
    return uart < HAL_UART_COUNT ? F_CPU_HZ / (8u * (uarts[uart].ubrr + 1u)) : 0u;
}

void hal_eeprom_read(uint16_t addr, void *dst, uint16_t n)
{
    uint8_t *d = dst;
    for (uint16_t i = 0; i < n; i++) {
        uint32_t a = (uint32_t)addr + i;
        d[i] = a < HAL_EEPROM_SIZE ? eeprom[a] : 0xFFu;
    }
}

int hal_eeprom_write(uint16_t addr, const void *src, uint16_t n)
{
    const uint8_t *s = src;
    if ((uint32_t)addr + n > HAL_EEPROM_SIZE) {
        return -HAL_EINVAL;
    }
    if (n > hal_eeprom_write_free()) {
        return -HAL_ENOSPC;
    }
    for (uint16_t i = 0; i < n; i++) {
        eq_addr[eq_head % EE_QLEN] = (uint16_t)(addr + i);
        eq_data[eq_head % EE_QLEN] = s[i];
        eq_head++;
    }
    return HAL_OK;
}

uint16_t hal_eeprom_write_free(void)
{
    return (uint16_t)(EE_QLEN - 1u - (eq_head - eq_tail));
}

uint16_t hal_eeprom_pending(void)
{
    return (uint16_t)((eq_head - eq_tail) + (ee_due_ns ? 1u : 0u));
}

bool hal_key_jumper(void)
{
    return key_jumper != 0;
}

void native_key_jumper(int fitted)
{
    key_jumper = fitted;
}

uint8_t hal_reset_cause(void)
{
    return reset_cause;
}

void hal_request_reset(void)
{
    reset_requested = 1;
}

void hal_pwm_write(const uint16_t pulse_us[HAL_PWM_COUNT])
{
    for (int i = 0; i < HAL_PWM_COUNT; i++) {
        uint16_t v = pulse_us[i];
        pwm_us[i] = v == 0 ? 0 : (v < 500u ? 500u : (v > 2500u ? 2500u : v));
    }
}

int hal_twi_start(uint8_t addr7, const uint8_t *tx, uint8_t ntx, uint8_t nrx)
{
    if (ntx > HAL_TWI_MAX || nrx > HAL_TWI_MAX || (ntx == 0 && nrx == 0)) {
        return -HAL_EINVAL;
    }
    if (twi.due_ns) {
        return -HAL_ENOSPC;
    }
    twi.addr = addr7;
    memcpy(twi.tx, tx, ntx);
    twi.ntx = ntx;
    twi.nrx = nrx;
    twi.result = HAL_TWI_BUSY;
    twi.due_ns = now_ns + (uint64_t)(1u + ntx + (nrx ? 1u + nrx : 0u)) * TWI_BYTE_NS;
    return HAL_OK;
}

uint8_t hal_twi_poll(uint8_t *rx)
{
    uint8_t r = twi.result;
    if (r == HAL_TWI_DONE) {
        memcpy(rx, twi.rx, twi.nrx);
    }
    if (r == HAL_TWI_DONE || r == HAL_TWI_NACK) {
        twi.result = HAL_TWI_IDLE;
    }
    return r;
}

/* The transaction on the wire, against the slave, at its completion time. */
static void twi_complete_script(void)
{
    bool ok = twi_script_n > 0 && (twi_script[0] & 1u) == 0;
    if (twi_script_n) {
        twi_script++;
        twi_script_n--;
    }
    for (uint8_t i = 0; ok && i < twi.nrx; i++) {
        if (!twi_script_n) {
            ok = false;
            break;
        }
        twi.rx[i] = *twi_script++;
        twi_script_n--;
    }
    twi.result = ok ? HAL_TWI_DONE : HAL_TWI_NACK;
    twi.due_ns = 0;
}

static void twi_complete(void)
{
    if (twi_script) {
        twi_complete_script();
        return;
    }
    uint64_t t_us = now_ns / 1000u;
    bool ok = true;
    if (twi.ntx) {
        ok = ms5837_slave_start(&baro, twi.addr, false, t_us);
        for (uint8_t i = 0; ok && i < twi.ntx; i++) {
            ok = ms5837_slave_write(&baro, twi.tx[i], t_us);
        }
    }
    if (ok && twi.nrx) {
        ok = ms5837_slave_start(&baro, twi.addr, true, t_us);
        for (uint8_t i = 0; ok && i < twi.nrx; i++) {
            twi.rx[i] = ms5837_slave_read(&baro, t_us);
        }
    }
    ms5837_slave_stop(&baro);
    twi.result = ok ? HAL_TWI_DONE : HAL_TWI_NACK;
    twi.due_ns = 0;
}

uint16_t hal_stack_free(void)
{
    return 0; /* measured on the AVR image only */
}

void hal_trace(uint8_t mark)
{
    (void)mark; /* cycles are measured on the AVR image */
}

void hal_cpu_load(uint16_t *busy_permille, uint32_t *step_cycles_max)
{
    *busy_permille = 0;
    *step_cycles_max = 0;
}

/* ---- the simulated peripherals ---- */

static uint64_t min_u64(uint64_t a, uint64_t b) { return a < b ? a : b; }

void native_run_us(uint32_t us)
{
    const uint64_t end = now_ns + (uint64_t)us * 1000u;
    while (now_ns < end) {
        /* The next event: a byte completes on a wire, an EEPROM byte is programmed, a tick. */
        uint64_t next = min_u64(end, tick_due_ns);
        for (int i = 0; i < HAL_UART_COUNT; i++) {
            nuart_t *u = &uarts[i];
            if (fifo_used(&u->wire_in)) {
                if (!u->rx_due_ns) {
                    u->rx_due_ns = now_ns + u->rx_byte_ns;
                }
                next = min_u64(next, u->rx_due_ns);
            }
            if (fifo_used(&u->tx)) {
                if (!u->tx_due_ns) {
                    u->tx_due_ns = now_ns + u->tx_byte_ns;
                }
                /* Waking on every byte: each is an event. Else only the ring running empty
                 * is: the bytes before it leave in a batch at whatever event comes first
                 * (nobody looks at the ring or the wire in between; the same bytes are on
                 * the wire at the end of the run). */
                next = min_u64(next, tx_wake_every ? u->tx_due_ns
                                                   : u->tx_due_ns + (fifo_used(&u->tx) - 1u) * u->tx_byte_ns);
            }
        }
        if (!ee_due_ns && eq_head != eq_tail) {
            ee_due_ns = now_ns + EE_BYTE_NS;
        }
        if (ee_due_ns) {
            next = min_u64(next, ee_due_ns);
        }
        if (twi.due_ns) {
            next = min_u64(next, twi.due_ns);
        }
        now_ns = next;

        int wake = 0;
        for (int i = 0; i < HAL_UART_COUNT; i++) {
            nuart_t *u = &uarts[i];
            if (u->rx_due_ns && u->rx_due_ns <= now_ns) {
                if (win_fe[i][u->wire_in.tail & (u->wire_in.size - 1u)]) {
                    u->lost++; /* FE, counted as the AVR port's RX interrupt counts it */
                }
                uint8_t c = fifo_get(&u->wire_in);
                if (fifo_free(&u->rx) > 1u) {
                    fifo_put(&u->rx, c);
                } else {
                    u->lost++;
                }
                u->rx_due_ns = 0;
                wake = 1;
            }
            while (u->tx_due_ns && u->tx_due_ns <= now_ns) {
                uint8_t c = fifo_get(&u->tx);
                if (fifo_free(&u->wire_out)) {
                    fifo_put(&u->wire_out, c);
                }
                /* back to back: the next byte starts as this one ends */
                u->tx_due_ns = (!tx_wake_every && fifo_used(&u->tx)) ? u->tx_due_ns + u->tx_byte_ns : 0;
                wake |= tx_wake_every || fifo_used(&u->tx) == 0;
            }
        }
        if (ee_due_ns && ee_due_ns <= now_ns) {
            uint16_t a = eq_addr[eq_tail % EE_QLEN];
            uint8_t v = eq_data[eq_tail % EE_QLEN];
            if (ee_cut_after == 0) {
                /* Power fails while this byte is programmed: erased, or half programmed. */
                ee_cut_after = -1;
                if (ee_cut_mode == NATIVE_TEAR_ERASED) {
                    eeprom[a] = 0xFFu;
                } else if (ee_cut_mode == NATIVE_TEAR_HALF) {
                    eeprom[a] = (uint8_t)(v | 0x0Fu); /* high nibble programmed, low still erased */
                }
                native_reset(1u);
                continue;
            }
            if (ee_cut_after > 0) {
                ee_cut_after--;
            }
            eeprom[a] = v;
            eq_tail++;
            ee_due_ns = 0;
            wake = 1;
        }
        if (twi.due_ns && twi.due_ns <= now_ns) {
            twi_complete();
            wake = 1;
        }
        if (tick_due_ns <= now_ns) {
            tick_due_ns += TICK_NS;
            if (!hung) {
                app_tick(&app);
            }
            wake = 1;
        }
        if (hung) {
            if (now_ns - wdt_fed_ns >= WDT_RESET_NS) {
                resets++;
                native_reset(8u);
            }
            continue;
        }
        if (wake) {
            wdt_fed_ns = now_ns;
            app_poll(&app);
        }
        if (reset_requested && fifo_used(&uarts[HAL_UART_HOST].tx) == 0) {
            resets++;
            native_reset(8u);
        }
    }
}

size_t native_feed_fe(uint8_t uart, const uint8_t *buf, const uint8_t *fe, size_t n)
{
    if (uart >= HAL_UART_COUNT) {
        return 0;
    }
    fifo_t *w = &uarts[uart].wire_in;
    size_t k = 0;
    while (k < n && fifo_free(w)) {
        win_fe[uart][w->head & (w->size - 1u)] = fe ? (fe[k] != 0) : 0;
        fifo_put(w, buf[k++]);
    }
    return k;
}

size_t native_feed(uint8_t uart, const uint8_t *buf, size_t n)
{
    return native_feed_fe(uart, buf, NULL, n);
}

size_t native_take(uint8_t uart, uint8_t *buf, size_t max)
{
    if (uart >= HAL_UART_COUNT) {
        return 0;
    }
    size_t k = 0;
    while (k < max && fifo_used(&uarts[uart].wire_out)) {
        buf[k++] = fifo_get(&uarts[uart].wire_out);
    }
    return k;
}

uint64_t native_time_us(void)
{
    return now_ns / 1000u;
}

uint32_t native_resets(void)
{
    return resets;
}

void native_eeprom_get(uint8_t *out)
{
    memcpy(out, eeprom, sizeof eeprom);
}

void native_eeprom_set(const uint8_t *in)
{
    memcpy(eeprom, in, sizeof eeprom);
}

uint16_t native_eeprom_pending(void)
{
    return hal_eeprom_pending();
}

uint16_t native_rx_lost(uint8_t uart)
{
    return hal_uart_rx_lost(uart);
}

void native_hang(void)
{
    hung = 1;
}

void native_pwm(uint16_t out[8])
{
    memcpy(out, pwm_us, sizeof pwm_us);
}

void native_ms5837(uint32_t d1, uint32_t d2, int present)
{
    ms5837_slave_set_raw(&baro, d1, d2);
    ms5837_slave_set_present(&baro, present != 0);
}

void native_ms5837_prom(const uint16_t prom[8])
{
    ms5837_slave_init(&baro, prom);
}

void native_set_millis(uint32_t ms)
{
    millis_offset = ms - (uint32_t)((now_ns - boot_ns) / 1000000u);
}

uint32_t native_uart_baud(uint8_t uart)
{
    return hal_uart_baud(uart);
}

void native_wire_baud(uint8_t uart, uint32_t baud)
{
    if (uart < HAL_UART_COUNT) {
        uarts[uart].wire_baud = baud;
        uart_timing(&uarts[uart]);
    }
}

void native_tx_wake(int every_byte)
{
    tx_wake_every = every_byte != 0;
}

void native_twi_script(const uint8_t *script, size_t n)
{
    twi_script = n ? script : NULL;
    twi_script_n = n;
}

size_t native_twi_script_left(void)
{
    return twi_script ? twi_script_n : 0;
}

void native_eeprom_cut(int32_t after_bytes, int mode)
{
    ee_cut_after = after_bytes;
    ee_cut_mode = mode;
}
