/*
 * main.c - AVR port: reset handling, the 50 Hz tick, sleep, watchdog, CPU-load and stack
 * measurement, and the loop that runs the core (app.h).
 *
 * Timer1 runs in fast PWM mode 14 at F_CPU/8 = 2 MHz with TOP = ICR1 = 39999: one overflow
 * every 20 ms, exactly 320000 CPU cycles, the 50 Hz tick; its compare B sequences the
 * actuator pulses within each period (pwm.c). GPIOR0 gets 1 before and 2 after each core step, 3
 * and 4 around each app_poll: one-cycle markers a simulator can time them by.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "app.h"
#include "hal.h"
#include "port.h"

/* simavr reads the MCU and clock from this section; it is not part of the flashed image. */
#include <avr/avr_mcu_section.h>
AVR_MCU(F_CPU, "atmega2560");

#define TIMER_TOP 39999u          /* 40000 counts of 0.5 us = 20 ms */
#define COUNTS_PER_SECOND 2000000UL
#define STACK_PAINT 0xC5u

static app_t app;

static volatile uint32_t ticks;       /* Timer1 compare matches since boot */
static volatile uint8_t tick_pending; /* compare matches the loop has not yet run app_tick for */
static bool reset_requested;

static uint16_t load_permille;
static uint32_t load_step_max;

/* The reset cause. MCUSR tells it when the application is the first code to run, but the
 * Mega's bootloader (stk500v2) reads MCUSR and clears it before it starts the application.
 * So the firmware also keeps a marker in .noinit RAM, which a reset does not clear: RUNNING
 * while it runs, REBOOT when it lets the watchdog bite on purpose. At power-on the RAM holds noise (a
 * 32-bit magic matches by chance with p = 2^-32). Behind a bootloader that cleared MCUSR, a
 * reset with RUNNING in the marker was the reset pin or the watchdog after a hang: the cause
 * then reads external | watchdog (0x0A). */
#define MARK_RUNNING 0x52554E21UL  /* "RUN!" */
#define MARK_REBOOT 0x52424F54UL   /* "RBOT" */
uint8_t mcusr_at_boot __attribute__((section(".noinit")));
volatile uint32_t reset_mark __attribute__((section(".noinit")));
static uint8_t reset_cause;

/* Before .data/.bss are set up: keep the reset cause, stop a watchdog that caused the
 * reset (it stays enabled at 15 ms otherwise), and paint the free RAM for the stack
 * high-water mark. Nothing is on the stack yet. */
void boot_early(void) __attribute__((naked, used, section(".init3")));
void boot_early(void)
{
    extern uint8_t _end;
    extern uint8_t __stack;
    mcusr_at_boot = MCUSR;
    MCUSR = 0;
    wdt_disable();
    for (uint8_t *p = &_end; p <= &__stack; p++) {
        *p = STACK_PAINT;
    }
}

ISR(TIMER1_OVF_vect)
{
    port_pwm_period();
    ticks++;
    if (tick_pending < 255u) {
        tick_pending++;
    }
}

/* Ticks since boot and the Timer1 count within the tick, consistent across the compare match. */
static void now_ticks(uint32_t *t_out, uint16_t *c_out)
{
    uint32_t t;
    uint16_t c;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        t = ticks;
        c = TCNT1;
        if (TIFR1 & _BV(TOV1)) { /* an overflow happened since we read ticks */
            c = TCNT1;
            if (c < TIMER_TOP / 2u) {
                t++;
            }
        }
    }
    *t_out = t;
    *c_out = c;
}

/* Timer1 counts (0.5 us each) modulo 2^32: wraps every 35.8 minutes, for differences only. */
static uint32_t now_counts(void)
{
    uint32_t t;
    uint16_t c;
    now_ticks(&t, &c);
    return t * (TIMER_TOP + 1u) + c;
}

/* 20 ms a tick plus the count within it: wraps at 2^32 ms (49.7 days), as hal.h says. */
uint32_t hal_millis(void)
{
    uint32_t t;
    uint16_t c;
    now_ticks(&t, &c);
    return t * (1000u / APP_TICK_HZ) + c / (uint16_t)(COUNTS_PER_SECOND / 1000u);
}

uint8_t hal_reset_cause(void)
{
    return reset_cause;
}

/* The cause from MCUSR when it has one (no bootloader), else from the .noinit marker. */
static void reset_cause_init(void)
{
    if (mcusr_at_boot & 0x0Fu) {
        reset_cause = mcusr_at_boot & 0x0Fu;
    } else if (reset_mark == MARK_REBOOT) {
        reset_cause = _BV(WDRF);
    } else if (reset_mark == MARK_RUNNING) {
        reset_cause = _BV(EXTRF) | _BV(WDRF); /* the pin, or the watchdog after a hang */
    } else {
        reset_cause = _BV(PORF);
    }
    reset_mark = MARK_RUNNING;
}

/* The watchdog at 8K cycles of its 128 kHz oscillator (64 ms) in system reset mode: a hang
 * resets within 64 ms of the last feed, with interrupts on or off; the loop feeds it at
 * least every 20 ms. (Interrupt-and-reset mode would mark the cause from its interrupt, but
 * the part only goes on to the reset once that interrupt has run: a hang inside a cli
 * section would never be reset.) */
static void watchdog_arm(void)
{
    wdt_reset();
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        WDTCSR = _BV(WDCE) | _BV(WDE);
        WDTCSR = _BV(WDE) | _BV(WDP1); /* system reset mode, 8K cycles: 64 ms */
    }
}

static void watchdog_feed(void)
{
    wdt_reset();
}

void hal_request_reset(void)
{
    reset_requested = true;
}

/* Walks down from the lowest byte known to be used until 128 painted bytes in a row: a
 * few thousand cycles, not a scan of all free RAM. A frame with an untouched hole longer
 * than that could hide deeper use; the simulator's full scan (bench) gives the exact mark. */
void hal_trace(uint8_t mark)
{
    GPIOR0 = mark;
}

uint16_t hal_stack_free(void)
{
    extern uint8_t _end;
    extern uint8_t __stack;
    static const volatile uint8_t *edge;
    if (edge == NULL) {
        edge = &__stack;
    }
    const volatile uint8_t *p = edge;
    for (uint8_t gap = 0; p > &_end && gap < 128u;) {
        p--;
        if (*p != STACK_PAINT) {
            edge = p;
            gap = 0;
        } else {
            gap++;
        }
    }
    return (uint16_t)(edge - &_end);
}

void hal_cpu_load(uint16_t *busy_permille, uint32_t *step_cycles_max)
{
    *busy_permille = load_permille;
    *step_cycles_max = load_step_max;
}

static void timer_init(void)
{
    /* ICR1 and OCR1x before TCCR1B (SIMAVR.md); mode 14, clk/8; no OC1x pin connected. */
    ICR1 = TIMER_TOP;
    OCR1A = TIMER_TOP;
    OCR1C = TIMER_TOP;
    TCCR1A = _BV(WGM11);
    TIMSK1 = _BV(TOIE1);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11);
}

int main(void)
{
    reset_cause_init();
    timer_init();
    port_pwm_init();
    port_twi_init();
    app_init(&app); /* ~10 ms with interrupts off (the mixer's pseudo-inverse, the stores' CRCs) */
    port_uart_init(); /* so the receivers start after it: no byte is half-taken meanwhile */
    watchdog_arm();
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();

    uint32_t busy = 0, step_max = 0;
    uint8_t ticks_in_second = 0;
    uint32_t t_wake = now_counts();
    bool poll = true;
    for (;;) {
        watchdog_feed();
        while (tick_pending) {
            /* Fed per step too: a busy second (signed frames cost ~110 000 cycles each)
             * can keep ticks pending for longer than the 64 ms timeout while every step
             * completes; a hang inside one still starves it. */
            watchdog_feed();
            ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { tick_pending--; }
            uint32_t t0 = now_counts();
            GPIOR0 = 1;
            app_tick(&app);
            GPIOR0 = 2;
            uint32_t d = now_counts() - t0;
            if (d > step_max) {
                step_max = d;
            }
            if (++ticks_in_second == APP_TICK_HZ) {
                ticks_in_second = 0;
                load_permille = (uint16_t)(busy / (COUNTS_PER_SECOND / 1000u));
                load_step_max = step_max * 8u; /* counts of 8 CPU cycles */
                busy = 0;
                step_max = 0;
            }
            GPIOR0 = 3;
            app_poll(&app);
            GPIOR0 = 4;
            poll = false;
        }
        if (poll) { /* woken for the loop, not just by a sensor byte or a pulse edge */
            GPIOR0 = 3;
            app_poll(&app);
            GPIOR0 = 4;
        }
        if (reset_requested && port_uart_tx_idle(HAL_UART_HOST)) {
            reset_mark = MARK_REBOOT;
            wdt_enable(WDTO_15MS);
            for (;;) {
            }
        }
        busy += now_counts() - t_wake;
        cli();
        if (!tick_pending && !port_uart_rx_pending() && !app_busy(&app)) {
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
        }
        sei();
        t_wake = now_counts();
        poll = tick_pending || port_uart_rx_pending() || app_busy(&app);
    }
}
