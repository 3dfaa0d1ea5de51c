/* port.h - what the AVR port's files share (not part of the HAL contract). */
#ifndef SUR_PORT_AVR_H
#define SUR_PORT_AVR_H

#include <stdbool.h>
#include <stdint.h>

/* A compiler barrier: stores and loads before it are not moved after it, nor later ones
 * before it. Used between a ring's data and the index that publishes it to the other side
 * (the ISR or the loop); the AVR has no store reordering of its own. */
#define PORT_BARRIER() __asm__ __volatile__("" ::: "memory")

void port_uart_init(void);
void port_pwm_init(void);
void port_pwm_period(void); /* from the Timer1 overflow: a new 20 ms period begins */
void port_twi_init(void);
bool port_uart_tx_idle(uint8_t uart);
bool port_uart_rx_pending(void); /* host bytes, or a sensor ring half full */

#endif
