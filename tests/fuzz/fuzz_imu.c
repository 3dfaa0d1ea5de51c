/* fuzz_imu.c - libFuzzer harness: bytes into USART2 of the native core (see fuzz_drive.h). */
#include "fuzz_drive.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_drive(2, data, size);
    return 0;
}
