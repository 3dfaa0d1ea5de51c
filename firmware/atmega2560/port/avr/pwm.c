/*
 * pwm.c - AVR port: the eight actuator pulses (hal.h), made one after the other by Timer1's
 * compare-B interrupt within each 20 ms period of Timer1 (main.c: fast PWM, mode 14, TOP =
 * ICR1 = 39999 at clk/8, 0.5 us a count; its overflow is the 50 Hz tick), as Arduino's
 * Servo library sequences its pulses: at the period's start the first pin goes high and
 * OCR1B is set to its end; each compare-B match ends the pulse in progress, starts the next
 * and moves OCR1B on. Pins: port A, Mega header pins 22..29 (no alternate functions):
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
static uint8_t slot;                                 /* channel whose pulse is in progress */
static uint16_t at;                                  /* Timer1 count where it ends */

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

/* From slot s on: the first channel with a pulse starts now and OCR1B gets its end; none
 * left: OCR1B beyond TOP, no more matches this period. */
static void start_from(uint8_t s)
{
    while (s < HAL_PWM_COUNT && cur[s] == 0) {
        s++;
    }
    slot = s;
    if (s < HAL_PWM_COUNT) {
        PWM_PORT |= (uint8_t)(1u << s);
        at = (uint16_t)(at + cur[s]);
        OCR1B = at;
    } else {
        OCR1B = 0xFFFFu;
    }
}

void port_pwm_period(void)
{
    for (uint8_t i = 0; i < HAL_PWM_COUNT; i++) {
        cur[i] = next_counts[i];
    }
    at = 0;
    start_from(0);
}

ISR(TIMER1_COMPB_vect)
{
    if (slot < HAL_PWM_COUNT) {
        PWM_PORT &= (uint8_t)~(1u << slot);
        start_from((uint8_t)(slot + 1u));
    }
}

void port_pwm_init(void)
{
    PWM_PORT = 0;
    PWM_DDR = 0xFFu;
    slot = HAL_PWM_COUNT;
    OCR1B = 0xFFFFu;
    TIMSK1 |= _BV(OCIE1B);
}
