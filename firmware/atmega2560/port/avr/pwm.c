/*
 * pwm.c - AVR port: the eight actuator pulses (hal.h), made one after the other by Timer1's
 * compare-B interrupt within each 20 ms period of Timer1 (main.c: fast PWM, mode 14, TOP =
 * ICR1 = 39999 at clk/8, 0.5 us a count; its overflow is the 50 Hz tick), as Arduino's
 * Servo library sequences its pulses: 50 us into the period the first pin goes high, and
 * each compare-B match ends the pulse in progress, starts the next and moves OCR1B on. Pins: port A, Mega header pins 22..29 (no alternate functions):
 *
 *   servo 0..3: PA0..PA3 (pins 22..25)     motor 0..3: PA4..PA7 (pins 26..29)
 *
 * Sequenced pulses are exact to the compare interrupt's latency (a few cycles; up to a few
 * us while another interrupt is served), well inside a servo's or an ESC's dead band, and
 * they leave timers 3..5 free. (Pins to avoid in simavr 1.6: PE4/PE5 are INT4/INT5, and a
 * low level there makes simavr poll the external interrupt every cycle, 30 times slower.)
 * New widths take effect at the next period, all together.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal.h"
#include "port.h"

#define MAX_COUNTS 4600u /* 2.3 ms: eight of them fit a 20 ms period */

#define PWM_PORT PORTA
#define PWM_DDR DDRA

static volatile uint16_t next_counts[HAL_PWM_COUNT]; /* set by hal_pwm_write; 0: no pulse */
static uint16_t cur[HAL_PWM_COUNT];                  /* the widths of this period */
static uint8_t pend;   /* what PORTA becomes at the next compare: one channel's bit, or 0 */
static uint16_t pend_w; /* that channel's width */
static uint8_t idx;    /* the next channel to consider */
static uint16_t at;    /* Timer1 count of the next compare */

#define START_COUNTS 100u /* the first edge 50 us into the period, also by compare B */

static uint16_t counts(uint16_t us)
{
    if (us == 0) {
        return 0;
    }
    uint32_t c = 2u * (uint32_t)(us < 500u ? 500u : us);
    return (uint16_t)(c > MAX_COUNTS ? MAX_COUNTS : c);
}

void hal_pwm_write(const uint16_t pulse_us[HAL_PWM_COUNT])
{
    uint16_t c[HAL_PWM_COUNT];
    for (uint8_t i = 0; i < HAL_PWM_COUNT; i++) {
        c[i] = counts(pulse_us[i]);
    }
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        for (uint8_t i = 0; i < HAL_PWM_COUNT; i++) {
            next_counts[i] = c[i];
        }
    }
}

/* The channel after the one pending: its bit (0 when none is left) and width. */
static void plan(void)
{
    while (idx < HAL_PWM_COUNT && cur[idx] == 0) {
        idx++;
    }
    if (idx < HAL_PWM_COUNT) {
        pend = (uint8_t)(1u << idx);
        pend_w = cur[idx];
        idx++;
    } else {
        pend = 0;
        pend_w = 0;
    }
}

void port_pwm_period(void)
{
    for (uint8_t i = 0; i < HAL_PWM_COUNT; i++) {
        cur[i] = next_counts[i];
    }
    idx = 0;
    plan();
    at = START_COUNTS;
    OCR1B = pend ? at : 0xFFFFu;
}

/* Every edge is this write, at the same point of the same interrupt: one pin's fall and the
 * next one's rise together, so each pulse is exactly its compare interval. */
ISR(TIMER1_COMPB_vect)
{
    PWM_PORT = pend;
    if (pend == 0) {
        OCR1B = 0xFFFFu; /* the sequence is over until the next period */
        return;
    }
    at = (uint16_t)(at + pend_w);
    plan();
    OCR1B = at;
}

void port_pwm_init(void)
{
    PWM_PORT = 0;
    PWM_DDR = 0xFFu;
    pend = 0;
    OCR1B = 0xFFFFu;
    TIMSK1 |= _BV(OCIE1B);
}
