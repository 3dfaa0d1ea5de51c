"""The firmware backends: the real AVR image in simavr (avr: AvrSim, its C shim and cffi
build) and the core on the native port through cffi (native: NativeSim, native_build). Both
offer the same surface to the world: feed/take bytes per USART, run in simulated time, the
actuator pulses, the MS5837 on the bus, EEPROM, resets and the harness's fault hooks."""
