"""The wires between the robot's parts: UART bit timing (uart_line)."""
