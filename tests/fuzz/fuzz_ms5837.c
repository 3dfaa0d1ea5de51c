/*
 * fuzz_ms5837.c - libFuzzer harness: the MS5837's answers on the TWI bus (the native port's
 * script, native_twi_script). The input is the script: per transaction the driver starts, one
 * byte (bit 0 set: the address is not acknowledged), then the bytes it reads (2 for a PROM
 * word, 3 for an ADC result). From power-on, the core runs until the script is used up (at
 * most 5 s of simulated time), then 0.3 s of NACKs (a sensor gone). The driver's CRC-4 check,
 * its compensation (the datasheet's 64-bit arithmetic) and the depth filter behind it meet
 * any PROM and any conversion result, at any point of the sequence.
 */
#include "fuzz_drive.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    native_eeprom_cut(-1, NATIVE_TEAR_NONE);
    native_power_on(1);
    native_tx_wake(0);
    native_twi_script(data, size);
    for (uint32_t t = 0; t < 5000000u && native_twi_script_left(); t += 50000u) {
        fuzz_run(50000u);
    }
    fuzz_run(300000u);
    native_twi_script(NULL, 0);
    return 0;
}
