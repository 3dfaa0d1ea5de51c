/* port.h - what the AVR port's files share (not part of the HAL contract). */
#ifndef SUR_PORT_AVR_H
#define SUR_PORT_AVR_H

#include <stdbool.h>
#include <stdint.h>

void port_uart_init(void);
bool port_uart_tx_idle(uint8_t uart);
bool port_uart_rx_pending(void);

#endif
