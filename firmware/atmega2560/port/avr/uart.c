/* uart.c - AVR port: USART0..2, 8N1, interrupt-driven RX and TX rings (hal.h). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal.h"
#include "port.h"
#include "ring.h"

/* U2X mode, UBRR = round(F_CPU / (8 * baud)) - 1. From 16 MHz: 115200 -> UBRR 16, 117647
 * baud (+2.1 %, as on every Arduino Mega, and as the Mega's 16U2 USB bridge makes it too);
 * 250000 -> UBRR 7, exact; 38400 -> UBRR 51, 38462 (+0.16 %); 9600 -> 207, 9615 (+0.16 %). */
static uint16_t ubrr_for(uint32_t baud)
{
    return (uint16_t)((F_CPU + 4u * baud) / (8u * baud) - 1u);
}

static uint8_t host_rx[128], host_tx[256], cam_rx[128], cam_tx[128], imu_rx[64], imu_tx[16];

typedef struct {
    ring_t rx, tx;
    volatile uint16_t lost;
} port_uart_t;

static port_uart_t uarts[HAL_UART_COUNT] = {
    {{host_rx, sizeof host_rx - 1u, 0, 0}, {host_tx, (uint8_t)(sizeof host_tx - 1u), 0, 0}, 0},
    {{cam_rx, sizeof cam_rx - 1u, 0, 0}, {cam_tx, sizeof cam_tx - 1u, 0, 0}, 0},
    {{imu_rx, sizeof imu_rx - 1u, 0, 0}, {imu_tx, sizeof imu_tx - 1u, 0, 0}, 0},
};

/* U2Xn before UBRRn: simavr works out the bit time when UBRRn is written (SIMAVR.md). */
#define SETUP(n, baud)                                                                   \
    do {                                                                                 \
        uint16_t ubrr = ubrr_for(baud);                                                  \
        UCSR##n##A = (uint8_t)_BV(U2X##n);                                               \
        UCSR##n##C = (uint8_t)(_BV(UCSZ##n##1) | _BV(UCSZ##n##0));                       \
        UBRR##n##H = (uint8_t)(ubrr >> 8);                                               \
        UBRR##n##L = (uint8_t)ubrr;                                                      \
        UCSR##n##B = (uint8_t)(_BV(RXEN##n) | _BV(TXEN##n) | _BV(RXCIE##n));             \
    } while (0)

void port_uart_init(void)
{
    SETUP(0, HAL_BAUD_HOST);
    SETUP(1, HAL_BAUD_CAMERA);
    SETUP(2, HAL_BAUD_IMU);
}

int hal_uart_set_baud(uint8_t uart, uint32_t baud)
{
    if (uart >= HAL_UART_COUNT || baud < 2400u || baud > 1000000u) {
        return -HAL_EINVAL;
    }
    uint16_t ubrr = ubrr_for(baud);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        switch (uart) {
        case 0: UBRR0H = (uint8_t)(ubrr >> 8); UBRR0L = (uint8_t)ubrr; break;
        case 1: UBRR1H = (uint8_t)(ubrr >> 8); UBRR1L = (uint8_t)ubrr; break;
        default: UBRR2H = (uint8_t)(ubrr >> 8); UBRR2L = (uint8_t)ubrr; break;
        }
    }
    return HAL_OK;
}

uint32_t hal_uart_baud(uint8_t uart)
{
    uint16_t ubrr;
    switch (uart) {
    case 0: ubrr = UBRR0; break;
    case 1: ubrr = UBRR1; break;
    case 2: ubrr = UBRR2; break;
    default: return 0;
    }
    return (uint32_t)(F_CPU / (8u * ((uint32_t)ubrr + 1u)));
}

/* The interrupts are written out on the ring's fields (ring.h's rules: the ISR owns one
 * index). At the camera's 250 kbaud a byte comes every 640 cycles during a burst, mostly
 * inside the 50 Hz step: the receive interrupt is a few instructions of assembly that save
 * only the 4 registers and SREG they use (~60 cycles in all; gcc's prologue for the same C
 * saved 11 and RAMPZ, ~88; with calls to the ring's helpers, ~190). As in C: status, then
 * the byte; a framing error or overrun counts as lost; the byte goes in at head while
 * head + 1 != tail (room), and only then does head move; a full ring counts it as lost. */
#define RX_ISR(n, buf)                                                                   \
    ISR(USART##n##_RX_vect, ISR_NAKED)                                                   \
    {                                                                                    \
        __asm__ __volatile__(                                                            \
            "push r24\n\t"                                                                \
            "in   r24, __SREG__\n\t"                                                      \
            "push r24\n\t"                                                                \
            "push r25\n\t"                                                                \
            "push r30\n\t"                                                                \
            "push r31\n\t"                                                                \
            "lds  r25, %[ucsra]\n\t"                                                      \
            "lds  r24, %[udr]\n\t"                                                        \
            "andi r25, %[err]\n\t"                                                        \
            "breq 1f\n\t"                                                                 \
            "lds  r30, %[lost]\n\t"                                                       \
            "lds  r31, %[lost]+1\n\t"                                                     \
            "adiw r30, 1\n\t"                                                             \
            "sts  %[lost]+1, r31\n\t"                                                     \
            "sts  %[lost], r30\n"                                                         \
            "1:\n\t"                                                                      \
            "lds  r30, %[head]\n\t"                                                       \
            "mov  r25, r30\n\t"                                                           \
            "subi r25, 0xFF\n\t"                                                          \
            "andi r25, %[mask]\n\t"                                                       \
            "lds  r31, %[tail]\n\t"                                                       \
            "cp   r25, r31\n\t"                                                           \
            "breq 2f\n\t"                                                                 \
            "ldi  r31, 0\n\t"                                                             \
            "subi r30, lo8(-(%[rb]))\n\t"                                                \
            "sbci r31, hi8(-(%[rb]))\n\t"                                                \
            "st   Z, r24\n\t"                                                             \
            "sts  %[head], r25\n\t"                                                       \
            "rjmp 3f\n"                                                                   \
            "2:\n\t"                                                                      \
            "lds  r30, %[lost]\n\t"                                                       \
            "lds  r31, %[lost]+1\n\t"                                                     \
            "adiw r30, 1\n\t"                                                             \
            "sts  %[lost]+1, r31\n\t"                                                     \
            "sts  %[lost], r30\n"                                                         \
            "3:\n\t"                                                                      \
            "pop  r31\n\t"                                                                \
            "pop  r30\n\t"                                                                \
            "pop  r25\n\t"                                                                \
            "pop  r24\n\t"                                                                \
            "out  __SREG__, r24\n\t"                                                      \
            "pop  r24\n\t"                                                                \
            "reti\n\t"                                                                    \
            ::[ucsra] "n"(_SFR_MEM_ADDR(UCSR##n##A)), [udr] "n"(_SFR_MEM_ADDR(UDR##n)),  \
            [err] "M"(_BV(FE##n) | _BV(DOR##n)), [lost] "i"(&uarts[n].lost),             \
            [head] "i"(&uarts[n].rx.head), [tail] "i"(&uarts[n].rx.tail),                \
            [mask] "M"(sizeof buf - 1u), [rb] "i"(buf));                                \
    }

#define TX_ISR(n)                                                                        \
    ISR(USART##n##_UDRE_vect)                                                            \
    {                                                                                    \
        port_uart_t *u = &uarts[n];                                                      \
        uint8_t t = u->tx.tail;                                                          \
        if (t != u->tx.head) {                                                           \
            UDR##n = u->tx.buf[t];                                                       \
            PORT_BARRIER(); /* the byte is read before its place is handed back */       \
            u->tx.tail = (uint8_t)((t + 1u) & u->tx.mask);                               \
        } else {                                                                         \
            UCSR##n##B &= (uint8_t)~_BV(UDRIE##n);                                       \
        }                                                                                \
    }

RX_ISR(0, host_rx)
RX_ISR(1, cam_rx)
RX_ISR(2, imu_rx)
TX_ISR(0)
TX_ISR(1)
TX_ISR(2)

static void tx_kick(uint8_t uart)
{
    switch (uart) {
    case 0: UCSR0B |= _BV(UDRIE0); break;
    case 1: UCSR1B |= _BV(UDRIE1); break;
    default: UCSR2B |= _BV(UDRIE2); break;
    }
}

size_t hal_uart_read(uint8_t uart, uint8_t *buf, size_t max)
{
    if (uart >= HAL_UART_COUNT) {
        return 0;
    }
    ring_t *r = &uarts[uart].rx;
    size_t n = 0;
    while (n < max && ring_used(r)) {
        buf[n++] = ring_get(r);
    }
    return n;
}

size_t hal_uart_write(uint8_t uart, const uint8_t *buf, size_t n)
{
    if (uart >= HAL_UART_COUNT) {
        return 0;
    }
    ring_t *r = &uarts[uart].tx;
    if (n > ring_free(r)) {
        return 0;
    }
    for (size_t i = 0; i < n; i++) {
        ring_put(r, buf[i]);
    }
    tx_kick(uart);
    return n;
}

size_t hal_uart_tx_free(uint8_t uart)
{
    return uart < HAL_UART_COUNT ? ring_free(&uarts[uart].tx) : 0;
}

bool port_uart_tx_idle(uint8_t uart)
{
    return uart >= HAL_UART_COUNT || ring_used(&uarts[uart].tx) == 0;
}

uint16_t hal_uart_rx_lost(uint8_t uart)
{
    uint16_t v = 0;
    if (uart < HAL_UART_COUNT) {
        ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { v = uarts[uart].lost; }
    }
    return v;
}

/* The loop has work now: a host byte (the protocol answers at once), or a sensor ring half
 * full (its bytes are otherwise taken at the next 50 Hz tick: the IMU's 33 bytes a tick fit
 * its 64-byte ring, a burst of camera reports may not fit its 128). */
bool port_uart_rx_pending(void)
{
    return ring_used(&uarts[HAL_UART_HOST].rx) != 0
        || ring_used(&uarts[HAL_UART_CAMERA].rx) >= (uint8_t)(sizeof cam_rx / 2u)
        || ring_used(&uarts[HAL_UART_IMU].rx) >= (uint8_t)(sizeof imu_rx / 2u);
}
