/*
 * twi.c - AVR port: an interrupt-driven TWI (I2C) master at 100 kHz (hal.h).
 *
 * One transaction: START, SLA+W and the bytes to write (if any), repeated START, SLA+R and
 * the bytes to read (ACK all but the last), STOP. The state machine follows its own phase,
 * not only TWSR: simavr 1.6 reports 0x28/0x30 after SLA+W where the part reports 0x18/0x20
 * (SIMAVR.md), so both are taken, as Arduino's Wire does.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal.h"
#include "port.h"

#define TW_STATUS_MASK 0xF8u

typedef enum { PH_IDLE = 0, PH_START, PH_SLA_W, PH_WRITE, PH_RSTART, PH_SLA_R, PH_READ } phase_t;

static volatile uint8_t result = HAL_TWI_IDLE;
static volatile phase_t phase;
static uint8_t sla, tx[HAL_TWI_MAX], rx[HAL_TWI_MAX];
static volatile uint8_t ntx, nrx, itx, irx;

static void go(uint8_t extra) { TWCR = (uint8_t)(_BV(TWINT) | _BV(TWEN) | _BV(TWIE) | extra); }

static void finish(uint8_t r)
{
    TWCR = (uint8_t)(_BV(TWINT) | _BV(TWEN) | _BV(TWSTO)); /* STOP, interrupt off */
    phase = PH_IDLE;
    result = r;
}

ISR(TWI_vect)
{
    uint8_t st = TWSR & TW_STATUS_MASK;
    switch (phase) {
    case PH_START:
    case PH_RSTART:
        if (st != 0x08u && st != 0x10u) {
            finish(HAL_TWI_NACK);
            return;
        }
        if (phase == PH_START && ntx > 0) {
            TWDR = (uint8_t)(sla << 1);
            phase = PH_SLA_W;
        } else {
            TWDR = (uint8_t)((sla << 1) | 1u);
            phase = PH_SLA_R;
        }
        go(0);
        return;
    case PH_SLA_W:
    case PH_WRITE:
        if (st != 0x18u && st != 0x28u) { /* 0x20 / 0x30: NACK */
            finish(HAL_TWI_NACK);
            return;
        }
        if (itx < ntx) {
            TWDR = tx[itx++];
            phase = PH_WRITE;
            go(0);
        } else if (nrx > 0) {
            phase = PH_RSTART;
            go(_BV(TWSTA));
        } else {
            finish(HAL_TWI_DONE);
        }
        return;
    case PH_SLA_R:
        if (st != 0x40u) { /* 0x48: NACK */
            finish(HAL_TWI_NACK);
            return;
        }
        phase = PH_READ;
        go(nrx > 1u ? _BV(TWEA) : 0);
        return;
    case PH_READ:
        if (st != 0x50u && st != 0x58u) {
            finish(HAL_TWI_NACK);
            return;
        }
        rx[irx++] = TWDR;
        if (irx < nrx) {
            go(irx + 1u < nrx ? _BV(TWEA) : 0);
        } else {
            finish(HAL_TWI_DONE);
        }
        return;
    default:
        TWCR = _BV(TWEN);
        return;
    }
}

int hal_twi_start(uint8_t addr7, const uint8_t *w, uint8_t nw, uint8_t nr)
{
    if (nw > HAL_TWI_MAX || nr > HAL_TWI_MAX || (nw == 0 && nr == 0)) {
        return -HAL_EINVAL;
    }
    if (phase != PH_IDLE) {
        return -HAL_ENOSPC;
    }
    for (uint8_t i = 0; i < nw; i++) {
        tx[i] = w[i];
    }
    sla = addr7;
    ntx = nw;
    nrx = nr;
    itx = irx = 0;
    result = HAL_TWI_BUSY;
    PORT_BARRIER();
    phase = PH_START;
    go(_BV(TWSTA));
    return HAL_OK;
}

uint8_t hal_twi_poll(uint8_t *out)
{
    uint8_t r = result;
    if (r == HAL_TWI_DONE) {
        for (uint8_t i = 0; i < nrx; i++) {
            out[i] = rx[i];
        }
    }
    if (r == HAL_TWI_DONE || r == HAL_TWI_NACK) {
        result = HAL_TWI_IDLE;
    }
    return r;
}

void port_twi_init(void)
{
    TWSR = 0;                                   /* prescaler 1 */
    TWBR = (uint8_t)((F_CPU / 100000UL - 16u) / 2u); /* 100 kHz: 72 */
    TWCR = _BV(TWEN);
}
