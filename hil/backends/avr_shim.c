/* avr_shim.c: simavr 1.6 runner core (see avr_shim.h for the contract).
 *
 * Facts this file relies on (../shared/SIMAVR.md):
 * - avr_init() sets avr->log to 1, which hides simavr's errors: we raise it.
 * - UART flags default to POLL_SLEEP|STDIO: POLL_SLEEP usleep()s on idle
 *   UCSRnA reads, so we clear them on all four UARTs.
 * - simavr's RX FIFO holds 63 bytes; more raised at once are dropped. We keep
 *   our own queue and move bytes in while the FIFO has room and RXEN is set,
 *   at every housekeeping point and on the UART's XON IRQ.
 * - The default sleep handler locks simulated time to the wall clock; we
 *   replace it with a no-op so a sleeping core jumps to its next cycle timer,
 *   and keep two timers of our own (housekeeping, deadline) that bound the
 *   jump. avr_reset() cancels all cycle timers, so the avr->reset hook re-arms
 *   ours (it runs after avr_cycle_timer_reset, also on a watchdog reset).
 * - AVR_IOCTL_EEPROM_GET/SET return -1 on success and -2 on a bad argument.
 */
#define _GNU_SOURCE
#include "avr_shim.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>
#include <simavr/sim_irq.h>
#include <simavr/sim_regbit.h>
#include <simavr/sim_cycle_timers.h>
#include <simavr/avr_uart.h>
#include <simavr/avr_eeprom.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_twi.h>

#include "parts/ms5837_slave.h"

DEFINE_FIFO(uint16_t, uart_fifo);

#define GPIOR0_DATA_ADDR 0x3E
#define EM_AVR_MACHINE 83
#define PTY_RX_HIGH 4096      /* stop reading the pty while this much is queued */
#define PTY_TX_HIGH 4096      /* drop pty output beyond this (nobody reading) */
#define PACE_AHEAD_S 0.001    /* let simulated time run this far ahead, then sleep */
#define PACE_BEHIND_S 0.100   /* further behind than this: re-anchor, no burst */
#define PACE_SLEEP_MAX_S 0.020

/* ---------------------------------------------------------------- byte queue */
typedef struct {
    uint8_t *buf;
    size_t cap, head, len, max;
} bq_t;

static int bq_reserve(bq_t *q, size_t extra)
{
    if (q->len + extra <= q->cap)
        return 0;
    if (q->len + extra > q->max)
        return -1;
    size_t cap = q->cap ? q->cap : 4096;
    while (cap < q->len + extra)
        cap *= 2;
    if (cap > q->max)
        cap = q->max;
    uint8_t *nb = malloc(cap);
    if (!nb)
        return -1;
    for (size_t i = 0; i < q->len; i++)
        nb[i] = q->buf[(q->head + i) % q->cap];
    free(q->buf);
    q->buf = nb;
    q->cap = cap;
    q->head = 0;
    return 0;
}

static int bq_push(bq_t *q, const uint8_t *d, size_t n)
{
    if (bq_reserve(q, n) < 0)
        return -1;
    for (size_t i = 0; i < n; i++)
        q->buf[(q->head + q->len + i) % q->cap] = d[i];
    q->len += n;
    return 0;
}

static size_t bq_pop(bq_t *q, uint8_t *d, size_t n)
{
    if (n > q->len)
        n = q->len;
    for (size_t i = 0; i < n; i++)
        d[i] = q->buf[(q->head + i) % q->cap];
    q->head = q->cap ? (q->head + n) % q->cap : 0;
    q->len -= n;
    return n;
}

/* Contiguous readable span at the head, for write(2). */
static size_t bq_span(const bq_t *q, const uint8_t **p)
{
    if (!q->len) {
        *p = NULL;
        return 0;
    }
    *p = q->buf + q->head;
    size_t to_end = q->cap - q->head;
    return q->len < to_end ? q->len : to_end;
}

static void bq_drop(bq_t *q, size_t n)
{
    if (n > q->len)
        n = q->len;
    q->head = (q->head + n) % q->cap;
    q->len -= n;
}

/* ---------------------------------------------------------------- state */
typedef struct {
    struct avrs *s;
    int index;
    avr_uart_t *port;        /* simavr's UART module (its FIFO and RXEN bit) */
    avr_irq_t *in_irq;
    bq_t rxq, txq;
    uint64_t tx_dropped;
    int pty_master, pty_slave; /* -1 when not bridged */
    char pty_name[128];
} uart_t;

struct avrs {
    avr_t *avr;
    elf_firmware_t fw;
    void (*orig_reset)(avr_t *);
    uart_t uart[AVRS_UARTS];

    /* core: held by avrs_run while the core executes and by every external
     * call that touches the core. gate/gate_cv/waiters let external calls in
     * at housekeeping points. */
    pthread_mutex_t core, gate;
    pthread_cond_t gate_cv;
    int waiters;                /* under gate; read relaxed by the run loop */
    volatile int stop_req;
    volatile int hk_due;        /* set by the housekeeping timer */
    int running;
    uint64_t deadline;
    uint32_t resets;
    int bootloader_clears_mcusr;
    int mcusr_clear_pending;
    int key_jumper;             /* harness: the key-clear jumper on PB0 (D53) to GND */

    /* Actuator pulses on port A (PA0..PA7): rising-edge cycle and last complete width. */
    uint64_t pwm_rise[AVRS_PWM_PINS];
    uint64_t pwm_fall[AVRS_PWM_PINS];
    uint32_t pwm_width[AVRS_PWM_PINS];
    avr_irq_t *pwm_irq[AVRS_PWM_PINS];
    /* The MS5837 on the TWI bus. */
    ms5837_slave_t baro;
    avr_irq_t *twi_irq;          /* two IRQs: [0] from the AVR's output, [1] into its input */
    /* A hang patch, undone at the next reset. */
    uint32_t patch_addr;
    uint8_t patch_orig[2];
    int patch_active;

    double pace, anchor_wall;
    uint64_t anchor_cycle;

    uint64_t *mark_cycle;
    uint8_t *mark_value;
    size_t mark_head, mark_len;
    uint64_t marks_lost;

    char log[AVRS_LOG_MAX];
    size_t log_len;
    int log_level;
};

static __thread char tls_log[512];  /* messages logged before an avr exists */

static void shim_logger(avr_t *avr, const int level, const char *fmt, va_list ap)
{
    struct avrs *s = avr ? (struct avrs *)avr->custom.data : NULL;
    int limit = s ? s->log_level : LOG_ERROR;
    if (level > limit)
        return;
    char line[512];
    vsnprintf(line, sizeof line, fmt, ap);
    if (level <= LOG_ERROR)
        fputs(line, stderr);  /* simavr errors must show (SIMAVR.md) */
    if (!s) {
        snprintf(tls_log, sizeof tls_log, "%s", line);
        return;
    }
    size_t n = strlen(line);
    if (s->log_len + n >= sizeof s->log)
        s->log_len = 0;  /* keep it simple: drop the old text */
    memcpy(s->log + s->log_len, line, n);
    s->log_len += n;
    s->log[s->log_len] = 0;
}

static void init_logger(void)
{
    avr_global_logger_set(shim_logger);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void sleep_s(double d)
{
    struct timespec ts;
    ts.tv_sec = (time_t)d;
    ts.tv_nsec = (long)((d - (double)ts.tv_sec) * 1e9);
    nanosleep(&ts, NULL);
}

/* ---------------------------------------------------------------- locking */
static void ext_begin(struct avrs *s)
{
    pthread_mutex_lock(&s->gate);
    __atomic_add_fetch(&s->waiters, 1, __ATOMIC_SEQ_CST);
    pthread_mutex_unlock(&s->gate);
    pthread_mutex_lock(&s->core);
}

static void ext_end(struct avrs *s)
{
    pthread_mutex_unlock(&s->core);
    pthread_mutex_lock(&s->gate);
    __atomic_sub_fetch(&s->waiters, 1, __ATOMIC_SEQ_CST);
    pthread_cond_broadcast(&s->gate_cv);
    pthread_mutex_unlock(&s->gate);
}

/* Run thread, holding core: let waiting external calls through. */
static void let_waiters_in(struct avrs *s)
{
    if (!__atomic_load_n(&s->waiters, __ATOMIC_RELAXED))
        return;
    pthread_mutex_unlock(&s->core);
    pthread_mutex_lock(&s->gate);
    while (s->waiters)
        pthread_cond_wait(&s->gate_cv, &s->gate);
    pthread_mutex_unlock(&s->gate);
    pthread_mutex_lock(&s->core);
}

/* ---------------------------------------------------------------- UART glue */
/* Moves queued bytes into simavr's FIFO while it has room. */
static void uart_pump(uart_t *u)
{
    avr_t *avr = u->s->avr;
    if (!u->port || !u->rxq.len || !avr_regbit_get(avr, u->port->rxen))
        return;
    while (u->rxq.len && !uart_fifo_isfull(&u->port->input)) {
        uint8_t b;
        bq_pop(&u->rxq, &b, 1);
        avr_raise_irq(u->in_irq, b);
    }
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    uart_t *u = param;
    uint8_t b = (uint8_t)value;
    size_t cap = u->pty_master >= 0 ? PTY_TX_HIGH : AVRS_TXQ_MAX;
    if (u->txq.len >= cap || bq_push(&u->txq, &b, 1) < 0)
        u->tx_dropped++;
}

static void on_uart_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    uart_pump(param);
}

static void pty_service(uart_t *u)
{
    if (u->pty_master < 0)
        return;
    /* TX: firmware -> pty */
    for (;;) {
        const uint8_t *p;
        size_t n = bq_span(&u->txq, &p);
        if (!n)
            break;
        ssize_t w = write(u->pty_master, p, n);
        if (w <= 0)
            break;  /* EAGAIN: the reader is slow; keep the bytes for later */
        bq_drop(&u->txq, (size_t)w);
    }
    /* RX: pty -> queue */
    if (u->rxq.len < PTY_RX_HIGH) {
        uint8_t tmp[PTY_RX_HIGH];
        ssize_t r = read(u->pty_master, tmp, PTY_RX_HIGH - u->rxq.len);
        if (r > 0)
            bq_push(&u->rxq, tmp, (size_t)r);
    }
}

/* ---------------------------------------------------------------- timers */
static avr_cycle_count_t hk_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)avr;
    struct avrs *s = param;
    s->hk_due = 1;
    return when + AVRS_POLL_CYCLES;
}

static avr_cycle_count_t deadline_timer(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)avr;
    (void)when;
    (void)param;
    return 0;  /* only there so a sleeping core stops at the deadline */
}

static void arm_timers(struct avrs *s)
{
    avr_t *avr = s->avr;
    avr_cycle_timer_register(avr, AVRS_POLL_CYCLES, hk_timer, s);
    if (s->running && s->deadline > avr->cycle)
        avr_cycle_timer_register(avr, s->deadline - avr->cycle, deadline_timer, s);
}

#include <simavr/avr_ioport.h>

/* The level an external circuit holds on PB0: low with the key-clear jumper fitted, high
 * (the pull-up) without. Set as the pin's input level and in PINB itself (simavr 1.6 does not
 * model pull-ups), again after every reset. */
/* simavr raises an input pin to its PORT bit when the pull-up is switched on: the jumper,
 * when fitted, pulls it down again after that. */
static avr_cycle_count_t key_jumper_pull_down(avr_t *avr, avr_cycle_count_t when, void *param)
{
    struct avrs *s = param;
    (void)when;
    if (s->key_jumper)
        avr->data[0x23] &= (uint8_t)~1u; /* PINB0 */
    return 0;
}

static void key_jumper_notify(struct avr_irq_t *irq, uint32_t value, void *param)
{
    struct avrs *s = param;
    (void)irq;
    /* The port's own hook (which sets PINB) runs after this one and a raise from inside a
     * hook is ignored: pull the pin down a cycle later, long before the firmware reads it. */
    if (s->key_jumper && value)
        avr_cycle_timer_register(s->avr, 1, key_jumper_pull_down, s);
}

static void apply_key_jumper(struct avrs *s)
{
    avr_irq_t *pin = avr_io_getirq(s->avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0);
    if (pin)
        avr_raise_irq(pin, s->key_jumper ? 0 : 1);
    if (s->key_jumper)
        s->avr->data[0x23] &= (uint8_t)~1u; /* PINB */
    else
        s->avr->data[0x23] |= 1u;
}

static void reset_hook(avr_t *avr)
{
    struct avrs *s = avr->custom.data;
    if (s->orig_reset)
        s->orig_reset(avr);
    s->resets++;
    s->mcusr_clear_pending = s->bootloader_clears_mcusr; /* simavr sets WDRF after this hook */
    if (s->patch_active) { /* a transient hang: the watchdog reset ends it */
        memcpy(avr->flash + s->patch_addr, s->patch_orig, 2);
        s->patch_active = 0;
    }
    memset(s->pwm_rise, 0, sizeof s->pwm_rise);
    apply_key_jumper(s);
    arm_timers(s);
}

static void gpior0_write(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    struct avrs *s = param;
    avr_core_watch_write(avr, addr, v);
    size_t slot = (s->mark_head + s->mark_len) % AVRS_MARK_MAX;
    if (s->mark_len == AVRS_MARK_MAX) {
        s->mark_head = (s->mark_head + 1) % AVRS_MARK_MAX;
        s->marks_lost++;
    } else {
        s->mark_len++;
    }
    s->mark_cycle[slot] = avr->cycle;
    s->mark_value[slot] = v;
}

static void sleep_noop(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    (void)how_long;
}

/* ---------------------------------------------------------------- life cycle */
static int check_elf(const char *path, char *err, int errlen)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, (size_t)errlen, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    unsigned char h[20];
    size_t n = fread(h, 1, sizeof h, f);
    fclose(f);
    if (n < sizeof h || memcmp(h, "\177ELF", 4) != 0) {
        snprintf(err, (size_t)errlen, "%s is not an ELF file", path);
        return -1;
    }
    if (h[4] != 1 || h[5] != 1) {
        snprintf(err, (size_t)errlen, "%s is not a 32-bit little-endian ELF (not AVR)", path);
        return -1;
    }
    int machine = h[18] | (h[19] << 8);
    if (machine != EM_AVR_MACHINE) {
        snprintf(err, (size_t)errlen, "%s is an ELF for machine %d, not AVR (%d)", path,
                 machine, EM_AVR_MACHINE);
        return -1;
    }
    return 0;
}

static void on_pwm_pin(struct avr_irq_t *irq, uint32_t value, void *param)
{
    struct avrs *s = param;
    (void)irq;
    int i = -1;
    for (int k = 0; k < AVRS_PWM_PINS; k++) {
        if (irq == s->pwm_irq[k]) {
            i = k;
        }
    }
    if (i < 0)
        return;
    uint64_t now = s->avr->cycle;
    if (value & 1u) {
        s->pwm_rise[i] = now;
    } else if (s->pwm_rise[i]) {
        s->pwm_width[i] = (uint32_t)(now - s->pwm_rise[i]);
        s->pwm_fall[i] = now;
        s->pwm_rise[i] = 0;
    }
}

/* The MS5837 slave on the AVR's TWI (simavr's examples/parts/i2c_eeprom.c pattern). */
static void on_twi(struct avr_irq_t *irq, uint32_t value, void *param)
{
    struct avrs *s = param;
    (void)irq;
    avr_twi_msg_irq_t v;
    v.u.v = value;
    uint64_t now_us = s->avr->cycle * 1000000ull / s->avr->frequency;
    uint8_t addr8 = v.u.twi.addr;
    if (v.u.twi.msg & TWI_COND_STOP)
        ms5837_slave_stop(&s->baro);
    if (v.u.twi.msg & TWI_COND_START) {
        if (ms5837_slave_start(&s->baro, addr8 >> 1, addr8 & 1u, now_us))
            avr_raise_irq(s->twi_irq + 1, avr_twi_irq_msg(TWI_COND_ACK, addr8, 1));
    }
    if (v.u.twi.msg & TWI_COND_WRITE) {
        if (ms5837_slave_write(&s->baro, v.u.twi.data, now_us))
            avr_raise_irq(s->twi_irq + 1, avr_twi_irq_msg(TWI_COND_ACK, addr8, 1));
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        avr_raise_irq(s->twi_irq + 1, avr_twi_irq_msg(TWI_COND_READ, addr8, ms5837_slave_read(&s->baro, now_us)));
    }
}

static void attach_parts(struct avrs *s)
{
    avr_t *avr = s->avr;
    for (int k = 0; k < AVRS_PWM_PINS; k++) {
        s->pwm_irq[k] = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('A'), k);
        if (s->pwm_irq[k])
            avr_irq_register_notify(s->pwm_irq[k], on_pwm_pin, s);
    }
    ms5837_slave_init_datasheet(&s->baro);
    static const char *names[2] = {"twi.ms5837.out", "twi.ms5837.in"};
    s->twi_irq = avr_alloc_irq(&avr->irq_pool, 0, 2, names);
    avr_irq_register_notify(s->twi_irq + 0, on_twi, s);
    avr_connect_irq(s->twi_irq + 1, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), s->twi_irq + 0);
}

int avrs_pwm(avrs_t *s, double *out_us, int n)
{
    ext_begin(s);
    uint64_t now = s->avr->cycle;
    double per_us = (double)s->avr->frequency / 1e6;
    for (int k = 0; k < n && k < AVRS_PWM_PINS; k++) {
        /* A channel that has had no complete pulse for 2 periods (40 ms) gives none. */
        int fresh = s->pwm_fall[k] && now - s->pwm_fall[k] < (uint64_t)(0.040 * s->avr->frequency);
        out_us[k] = fresh ? s->pwm_width[k] / per_us : 0.0;
    }
    ext_end(s);
    return n < AVRS_PWM_PINS ? n : AVRS_PWM_PINS;
}

void avrs_ms5837(avrs_t *s, uint32_t d1, uint32_t d2, int present)
{
    ext_begin(s);
    ms5837_slave_set_raw(&s->baro, d1, d2);
    ms5837_slave_set_present(&s->baro, present != 0);
    ext_end(s);
}

int avrs_patch_until_reset(avrs_t *s, uint32_t addr, const uint8_t *buf)
{
    if ((uint64_t)addr + 2 > (uint64_t)s->avr->flashend + 1)
        return -1;
    ext_begin(s);
    if (!s->patch_active) {
        memcpy(s->patch_orig, s->avr->flash + addr, 2);
        s->patch_addr = addr;
        s->patch_active = 1;
    }
    memcpy(s->avr->flash + addr, buf, 2);
    ext_end(s);
    return 0;
}

avrs_t *avrs_new(const char *elf_path, const char *mmcu_default, uint32_t freq_default,
                 int log_level, char *err, int errlen)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    pthread_once(&once, init_logger);

    if (check_elf(elf_path, err, errlen) < 0)
        return NULL;
    struct avrs *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, (size_t)errlen, "out of memory");
        return NULL;
    }
    s->log_level = log_level;
    tls_log[0] = 0;
    if (elf_read_firmware(elf_path, &s->fw) != 0) {
        snprintf(err, (size_t)errlen, "simavr cannot read %s%s%s", elf_path,
                 tls_log[0] ? ": " : "", tls_log);
        free(s);
        return NULL;
    }
    if (s->fw.flashsize == 0) {
        snprintf(err, (size_t)errlen, "%s holds no program for the AVR (no loadable flash)",
                 elf_path);
        free(s->fw.flash);
        free(s->fw.eeprom);
        free(s);
        return NULL;
    }
    const char *mmcu = s->fw.mmcu[0] ? s->fw.mmcu : (mmcu_default ? mmcu_default : "atmega2560");
    s->avr = avr_make_mcu_by_name(mmcu);
    if (!s->avr) {
        snprintf(err, (size_t)errlen, "simavr has no core for mcu '%s' (from %s)", mmcu,
                 s->fw.mmcu[0] ? "the .mmcu section" : "the default");
        free(s->fw.flash);
        free(s->fw.eeprom);
        free(s);
        return NULL;
    }
    avr_t *avr = s->avr;
    avr->custom.data = s;
    avr_init(avr);
    avr->log = (uint8_t)(log_level & 0xF);
    avr_load_firmware(avr, &s->fw);
    avr->frequency = s->fw.frequency ? s->fw.frequency : (freq_default ? freq_default : 16000000u);
    avr->log = (uint8_t)(log_level & 0xF);  /* the firmware's .mmcu may set it too */
    avr->sleep = sleep_noop;
    s->orig_reset = avr->reset;
    avr->reset = reset_hook;

    pthread_mutex_init(&s->core, NULL);
    pthread_mutex_init(&s->gate, NULL);
    pthread_cond_init(&s->gate_cv, NULL);

    s->mark_cycle = calloc(AVRS_MARK_MAX, sizeof *s->mark_cycle);
    s->mark_value = calloc(AVRS_MARK_MAX, 1);
    avr_register_io_write(avr, GPIOR0_DATA_ADDR, gpior0_write, s);

    for (int i = 0; i < AVRS_UARTS; i++) {
        uart_t *u = &s->uart[i];
        u->s = s;
        u->index = i;
        u->pty_master = u->pty_slave = -1;
        u->rxq.max = AVRS_RXQ_MAX;
        u->txq.max = AVRS_TXQ_MAX;
    }
    for (avr_io_t *io = avr->io_port; io; io = io->next) {
        if (!io->kind || strcmp(io->kind, "uart") != 0)
            continue;
        avr_uart_t *p = (avr_uart_t *)io;
        int i = p->name - '0';
        if (i < 0 || i >= AVRS_UARTS)
            continue;
        uart_t *u = &s->uart[i];
        u->port = p;
        uint32_t flags = 0;
        avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS(p->name), &flags);
        u->in_irq = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(p->name), UART_IRQ_INPUT);
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(p->name), UART_IRQ_OUTPUT),
                                on_uart_out, u);
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ(p->name), UART_IRQ_OUT_XON),
                                on_uart_xon, u);
    }
    attach_parts(s);
    avr_irq_register_notify(avr_io_getirq(s->avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0), key_jumper_notify, s);
    apply_key_jumper(s);
    arm_timers(s);
    return s;
}

void avrs_free(avrs_t *s)
{
    if (!s)
        return;
    for (int i = 0; i < AVRS_UARTS; i++) {
        uart_t *u = &s->uart[i];
        if (u->pty_master >= 0)
            close(u->pty_master);
        if (u->pty_slave >= 0)
            close(u->pty_slave);
        free(u->rxq.buf);
        free(u->txq.buf);
    }
    avr_terminate(s->avr);
    free(s->avr);
    free(s->fw.flash);
    free(s->fw.eeprom);
    free(s->mark_cycle);
    free(s->mark_value);
    pthread_mutex_destroy(&s->core);
    pthread_mutex_destroy(&s->gate);
    pthread_cond_destroy(&s->gate_cv);
    free(s);
}

const char *avrs_mmcu(avrs_t *s) { return s->avr->mmcu; }
uint32_t avrs_frequency(avrs_t *s) { return s->avr->frequency; }
uint64_t avrs_cycle(avrs_t *s) { return __atomic_load_n(&s->avr->cycle, __ATOMIC_RELAXED); }
uint32_t avrs_pc(avrs_t *s) { return s->avr->pc; }
int avrs_state(avrs_t *s) { return s->avr->state; }
uint32_t avrs_reset_count(avrs_t *s) { return s->resets; }
int avrs_ramend(avrs_t *s) { return s->avr->ramend; }
int avrs_eeprom_size(avrs_t *s) { return (int)s->avr->e2end + 1; }

/* ---------------------------------------------------------------- run loop */
static void pace_anchor(struct avrs *s, double pace)
{
    s->pace = pace;
    s->anchor_wall = now_s();
    s->anchor_cycle = s->avr->cycle;
}

/* Sleeps up to d seconds, less when a pty has input: a person's ground station then gets
 * its answer at once, not after the pacing sleep (which would add up to PACE_SLEEP_MAX_S
 * to every request/response round trip). */
static void pace_sleep(struct avrs *s, double d)
{
    struct pollfd fds[AVRS_UARTS];
    int n = 0;
    for (int i = 0; i < AVRS_UARTS; i++) {
        if (s->uart[i].pty_master >= 0) {
            fds[n].fd = s->uart[i].pty_master;
            fds[n].events = POLLIN;
            fds[n].revents = 0;
            n++;
        }
    }
    int ms = (int)(d * 1000.0);
    if (n == 0 || ms < 1) {
        sleep_s(d);
        return;
    }
    (void)poll(fds, (nfds_t)n, ms);
}

static void pace_wait(struct avrs *s)
{
    if (s->pace <= 0)
        return;
    double sim = (double)(s->avr->cycle - s->anchor_cycle) / (double)s->avr->frequency;
    double ahead = s->anchor_wall + sim / s->pace - now_s();
    if (ahead > PACE_AHEAD_S) {
        pthread_mutex_unlock(&s->core);   /* external calls may run meanwhile */
        pace_sleep(s, ahead < PACE_SLEEP_MAX_S ? ahead : PACE_SLEEP_MAX_S);
        pthread_mutex_lock(&s->core);
    } else if (ahead < -PACE_BEHIND_S) {
        pace_anchor(s, s->pace);          /* host too slow: do not burst to catch up */
    }
}

static void housekeeping(struct avrs *s)
{
    for (int i = 0; i < AVRS_UARTS; i++) {
        pty_service(&s->uart[i]);
        uart_pump(&s->uart[i]);
    }
    let_waiters_in(s);
    pace_wait(s);
}

int avrs_run(avrs_t *s, uint64_t n, double pace)
{
    pthread_mutex_lock(&s->core);
    avr_t *avr = s->avr;
    s->stop_req = 0;
    if (pace != s->pace)
        pace_anchor(s, pace);
    s->running = 1;
    s->deadline = avr->cycle + n;
    if (n)
        avr_cycle_timer_register(avr, n, deadline_timer, s);
    int result = AVRS_RUN_DONE;
    housekeeping(s);
    while (avr->cycle < s->deadline) {
        if (s->mcusr_clear_pending) {
            avr->data[0x54] = 0; /* MCUSR, as the Mega's stk500v2 bootloader leaves it */
            s->mcusr_clear_pending = 0;
        }
        int st = avr_run(avr);
        if (st != cpu_Running && st != cpu_Sleeping) {
            result = AVRS_RUN_HALTED;
            break;
        }
        if (s->hk_due) {
            s->hk_due = 0;
            housekeeping(s);
            if (s->stop_req) {
                result = AVRS_RUN_STOPPED;
                break;
            }
        }
    }
    avr_cycle_timer_cancel(avr, deadline_timer, s);
    s->running = 0;
    for (int i = 0; i < AVRS_UARTS; i++)
        pty_service(&s->uart[i]);
    pthread_mutex_unlock(&s->core);
    return result;
}

void avrs_stop(avrs_t *s)
{
    s->stop_req = 1;
}

void avrs_reset(avrs_t *s)
{
    ext_begin(s);
    avr_reset(s->avr);  /* reset_hook re-arms the timers */
    ext_end(s);
}

/* ---------------------------------------------------------------- UART API */
static uart_t *get_uart(avrs_t *s, int i)
{
    if (i < 0 || i >= AVRS_UARTS || !s->uart[i].port)
        return NULL;
    return &s->uart[i];
}

int avrs_feed(avrs_t *s, int uart, const uint8_t *data, int n)
{
    uart_t *u = get_uart(s, uart);
    if (!u || n < 0)
        return -1;
    ext_begin(s);
    int r = bq_push(&u->rxq, data, (size_t)n) < 0 ? -1 : n;
    if (!s->running)
        uart_pump(u);
    ext_end(s);
    return r;
}

int avrs_rx_pending(avrs_t *s, int uart)
{
    uart_t *u = get_uart(s, uart);
    if (!u)
        return -1;
    ext_begin(s);
    int r = (int)u->rxq.len;
    ext_end(s);
    return r;
}

int avrs_take(avrs_t *s, int uart, uint8_t *buf, int max)
{
    uart_t *u = get_uart(s, uart);
    if (!u || max < 0)
        return -1;
    ext_begin(s);
    int r = u->pty_master >= 0 ? 0 : (int)bq_pop(&u->txq, buf, (size_t)max);
    ext_end(s);
    return r;
}

uint64_t avrs_tx_dropped(avrs_t *s, int uart)
{
    uart_t *u = get_uart(s, uart);
    return u ? u->tx_dropped : 0;
}

int avrs_open_pty(avrs_t *s, int uart, char *name, int namelen)
{
    uart_t *u = get_uart(s, uart);
    if (!u)
        return -1;
    ext_begin(s);
    int rc = -1;
    if (u->pty_master >= 0) {
        snprintf(name, (size_t)namelen, "%s", u->pty_name);
        rc = 0;
        goto out;
    }
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (m < 0)
        goto out;
    if (grantpt(m) < 0 || unlockpt(m) < 0 || ptsname_r(m, u->pty_name, sizeof u->pty_name)) {
        close(m);
        goto out;
    }
    /* Hold the slave open: the master then never sees EIO/HUP between
     * clients, and the line settings below stay in force. */
    int sl = open(u->pty_name, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (sl < 0) {
        close(m);
        goto out;
    }
    struct termios t;
    if (tcgetattr(sl, &t) == 0) {
        cfmakeraw(&t);
        cfsetispeed(&t, B115200);
        cfsetospeed(&t, B115200);
        tcsetattr(sl, TCSANOW, &t);
    }
    u->pty_master = m;
    u->pty_slave = sl;
    u->txq.len = 0;  /* output before the bridge went to take(); start clean */
    snprintf(name, (size_t)namelen, "%s", u->pty_name);
    rc = 0;
out:
    ext_end(s);
    return rc;
}

/* ---------------------------------------------------------------- memories */
int avrs_eeprom_read(avrs_t *s, uint8_t *buf, int offset, int n)
{
    if (offset < 0 || n <= 0 || offset + n > avrs_eeprom_size(s))
        return -1;
    ext_begin(s);
    avr_eeprom_desc_t d = {.ee = buf, .offset = (uint16_t)offset, .size = (uint32_t)n};
    int rc = avr_ioctl(s->avr, AVR_IOCTL_EEPROM_GET, &d);  /* -1 is success */
    ext_end(s);
    return rc == -2 ? -1 : 0;
}

int avrs_eeprom_write(avrs_t *s, const uint8_t *buf, int offset, int n)
{
    if (offset < 0 || n <= 0 || offset + n > avrs_eeprom_size(s))
        return -1;
    ext_begin(s);
    avr_eeprom_desc_t d = {.ee = (uint8_t *)buf, .offset = (uint16_t)offset, .size = (uint32_t)n};
    int rc = avr_ioctl(s->avr, AVR_IOCTL_EEPROM_SET, &d);  /* -1 is success */
    ext_end(s);
    return rc == -2 ? -1 : 0;
}

int avrs_read_ram(avrs_t *s, uint32_t addr, uint8_t *buf, int n)
{
    if (n < 0 || (uint64_t)addr + (uint64_t)n > (uint64_t)s->avr->ramend + 1)
        return -1;
    ext_begin(s);
    memcpy(buf, s->avr->data + addr, (size_t)n);
    ext_end(s);
    return n;
}

int avrs_write_ram(avrs_t *s, uint32_t addr, const uint8_t *buf, int n)
{
    if (n < 0 || (uint64_t)addr + (uint64_t)n > (uint64_t)s->avr->ramend + 1)
        return -1;
    ext_begin(s);
    memcpy(s->avr->data + addr, buf, (size_t)n);
    ext_end(s);
    return n;
}

void avrs_set_bootloader_clears_mcusr(avrs_t *s, int on) { s->bootloader_clears_mcusr = on; }

void avrs_key_jumper(avrs_t *s, int fitted)
{
    ext_begin(s);
    s->key_jumper = fitted;
    apply_key_jumper(s);
    ext_end(s);
}

int avrs_write_flash(avrs_t *s, uint32_t addr, const uint8_t *buf, int n)
{
    if (n < 0 || (uint64_t)addr + (uint64_t)n > (uint64_t)s->avr->flashend + 1)
        return -1;
    ext_begin(s);
    memcpy(s->avr->flash + addr, buf, (size_t)n);
    ext_end(s);
    return n;
}

int avrs_has_mmcu_section(avrs_t *s) { return s->fw.mmcu[0] != 0; }

int avrs_markers(avrs_t *s, uint64_t *cycles, uint8_t *values, int max)
{
    ext_begin(s);
    int n = 0;
    while (n < max && s->mark_len) {
        cycles[n] = s->mark_cycle[s->mark_head];
        values[n] = s->mark_value[s->mark_head];
        s->mark_head = (s->mark_head + 1) % AVRS_MARK_MAX;
        s->mark_len--;
        n++;
    }
    ext_end(s);
    return n;
}

uint64_t avrs_marks_lost(avrs_t *s) { return s->marks_lost; }

int avrs_log(avrs_t *s, char *buf, int max)
{
    if (max <= 0)
        return 0;
    ext_begin(s);
    size_t n = s->log_len < (size_t)max - 1 ? s->log_len : (size_t)max - 1;
    memcpy(buf, s->log, n);
    buf[n] = 0;
    /* keep the tail that did not fit */
    memmove(s->log, s->log + n, s->log_len - n);
    s->log_len -= n;
    ext_end(s);
    return (int)n;
}
