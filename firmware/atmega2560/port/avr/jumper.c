/* jumper.c - the key-clear jumper (hal.h): pin D53 (PB0) of the Mega, read once at boot
 * with its pull-up. PB0 is the SPI's SS, unused (no SPI here); the pin sits beside a GND
 * pin at the end of the double header, so one jumper shorts them. Not PE4/PE5: driven
 * INT4/INT5 pins slow simavr 30 times (docs/firmware.md). */
#include "hal.h"

#include <avr/io.h>
#include <util/delay.h>

bool hal_key_jumper(void)
{
    DDRB &= (uint8_t)~_BV(PB0);
    PORTB |= _BV(PB0); /* pull-up: an open pin reads 1 */
    _delay_us(50);     /* the pull-up (20..50 kOhm) charges the pin and a cable well within this */
    return (PINB & _BV(PB0)) == 0;
}
