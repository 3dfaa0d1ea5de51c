/* sense.c - see sense.h. */
#include "sense.h"
#include "hal.h"

#include <string.h>

void sense_init(sense_t *s, uint32_t now_ms)
{
    memset(s, 0, sizeof *s);
    jy901_init(&s->imu);
    ms5837_init(&s->baro, now_ms);
    s->imu_last_ms = now_ms;
    s->cfg_last_try_ms = now_ms;
}

bool sense_imu_ok(const sense_t *s, uint32_t now_ms, uint32_t max_age_ms)
{
    return s->imu_seen && (uint32_t)(now_ms - s->imu_last_ms) <= max_age_ms;
}

static void imu_setup(sense_t *s, uint32_t now_ms, bool autocfg)
{
    if (s->cfg_step == 0) {
        if (!autocfg || sense_imu_ok(s, now_ms, IMU_SILENT_MS)
            || (uint32_t)(now_ms - s->cfg_last_try_ms) < (s->cfg_tries ? SENSE_RETRY_MS : IMU_SILENT_MS)) {
            return;
        }
        (void)hal_uart_set_baud(HAL_UART_IMU, 9600u); /* the module's factory rate */
        s->cfg_step = 1;
        s->cfg_t_ms = now_ms;
        s->cfg_tries++;
        return;
    }
    if ((uint32_t)(now_ms - s->cfg_t_ms) < SENSE_CMD_GAP_MS) {
        return;
    }
    if (s->cfg_step <= JY901_SETUP_CMDS) {
        uint8_t cmd[JY901_CMD_LEN];
        jy901_setup_cmd((uint8_t)(s->cfg_step - 1u), cmd);
        if (hal_uart_write(HAL_UART_IMU, cmd, sizeof cmd) == sizeof cmd) {
            s->cfg_step++;
            s->cfg_t_ms = now_ms;
        }
        return;
    }
    (void)hal_uart_set_baud(HAL_UART_IMU, HAL_BAUD_IMU);
    s->cfg_step = 0;
    s->cfg_last_try_ms = now_ms;
}

void sense_poll(sense_t *s, uint32_t now_ms, bool autocfg)
{
    uint8_t buf[16];
    size_t n;
    while ((n = hal_uart_read(HAL_UART_IMU, buf, sizeof buf)) > 0) {
        if (s->cfg_step != 0) {
            continue; /* at 9600 for the setup: what arrives is not for the parser */
        }
        uint8_t got = jy901_feed(&s->imu, buf, (uint8_t)n);
        s->imu_new |= got;
        if (got & JY901_GOT_ANGLE) {
            s->imu_last_ms = now_ms;
            s->imu_seen = true;
        }
    }
    imu_setup(s, now_ms, autocfg);
    if (ms5837_poll(&s->baro, now_ms)) {
        s->baro_new = true;
    }
}
