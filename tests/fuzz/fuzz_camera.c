/* fuzz_camera.c - libFuzzer harness: bytes into USART1 of the native core (see fuzz_drive.h). */
#include "fuzz_drive.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_drive(1, data, size);
    return 0;
}
