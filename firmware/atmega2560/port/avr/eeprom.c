/* eeprom.c - AVR port: EEPROM reads, and a write queue the EE_READY interrupt drains, one
 * byte per 3.4 ms programming time, so the main loop never waits for the EEPROM (hal.h). */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal.h"
#include "port.h"

#define QLEN 64u /* power of two */

static uint16_t q_addr[QLEN];
static uint8_t q_data[QLEN];
static volatile uint8_t q_head, q_tail; /* head: main loop, tail: ISR */

static uint8_t q_used(void) { return (uint8_t)((q_head - q_tail) & (QLEN - 1u)); }

/* Programs the byte at the queue's tail. Interrupts off, EEPE clear, queue not empty. */
static void program_next(void)
{
    uint8_t t = q_tail;
    EEAR = q_addr[t];
    EEDR = q_data[t];
    PORT_BARRIER();
    /* EEMPE then EEPE within four cycles. */
    EECR |= _BV(EEMPE);
    EECR |= _BV(EEPE);
    q_tail = (uint8_t)((t + 1u) & (QLEN - 1u));
}

ISR(EE_READY_vect)
{
    if (q_head == q_tail) {
        EECR &= (uint8_t)~_BV(EERIE);
        return;
    }
    program_next();
}

/* Starts the writer when it is not running. On the part, EE_READY is a level interrupt
 * that fires whenever EEPE is clear; simavr raises it only 3.4 ms after a write, never for
 * an idle EEPROM. Programming the first byte here and letting the interrupt take the rest
 * is right for both. */
static void kick(void)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        if (q_head != q_tail && !(EECR & _BV(EERIE))) {
            if (!(EECR & _BV(EEPE))) {
                program_next();
            }
            EECR |= _BV(EERIE);
        }
    }
}

void hal_eeprom_read(uint16_t addr, void *dst, uint16_t n)
{
    uint8_t *d = dst;
    /* Pause the writer between bytes, wait for the byte in progress, read, resume. */
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { EECR &= (uint8_t)~_BV(EERIE); }
    eeprom_busy_wait();
    for (uint16_t i = 0; i < n; i++) {
        uint16_t a = (uint16_t)(addr + i);
        d[i] = a < HAL_EEPROM_SIZE ? eeprom_read_byte((const uint8_t *)(uintptr_t)a) : 0xFFu;
    }
    kick();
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
        uint8_t h = q_head;
        q_addr[h] = (uint16_t)(addr + i);
        q_data[h] = s[i];
        PORT_BARRIER(); /* the entry is in place before the index publishes it to the ISR */
        q_head = (uint8_t)((h + 1u) & (QLEN - 1u));
    }
    kick();
    return HAL_OK;
}

uint16_t hal_eeprom_write_free(void)
{
    return (uint16_t)(QLEN - 1u - q_used());
}

uint16_t hal_eeprom_pending(void)
{
    /* Queued bytes, plus the one being programmed. */
    return (uint16_t)(q_used() + ((EECR & _BV(EEPE)) ? 1u : 0u));
}
