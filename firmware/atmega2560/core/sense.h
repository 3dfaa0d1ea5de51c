/*
 * sense.h - the robot's own sensors: the JY901 on its UART (with the one-time setup of a
 * factory-fresh module) and the MS5837 on TWI, and whether each is healthy.
 *
 * IMU: bytes from HAL_UART_IMU go through the JY901 parser. An IMU whose last good packet
 * is older than IMU_SILENT_MS is silent. With IMU_AUTOCFG set, a silent IMU is taken for a
 * factory-fresh module (9600 baud, 10 Hz): the USART goes to 9600, the setup commands go out
 * (unlock, 50 Hz, acc + gyro + angle, 38400 baud, save, SENSE_CMD_GAP_MS apart), and the
 * USART comes back to 38400; this repeats every SENSE_RETRY_MS while it stays silent.
 */
#ifndef SUR_SENSE_H
#define SUR_SENSE_H

#include <stdbool.h>
#include <stdint.h>
#include "jy901.h"
#include "ms5837.h"

#define IMU_SILENT_MS 1500u    /* before a setup is tried */
#define SENSE_CMD_GAP_MS 60u
#define SENSE_RETRY_MS 4000u

typedef struct {
    jy901_t imu;
    ms5837_t baro;
    uint32_t imu_last_ms;   /* last packet with an angle */
    bool imu_seen;          /* any angle packet since boot */
    uint8_t imu_new;        /* JY901_GOT_* since the last sense_take_imu */
    uint8_t cfg_step;       /* 0: not configuring; 1..JY901_SETUP_CMDS+1 */
    uint32_t cfg_t_ms;
    uint32_t cfg_last_try_ms;
    uint16_t cfg_tries;
    bool baro_new;
} sense_t;

void sense_init(sense_t *s, uint32_t now_ms);

/* Reads the IMU UART, runs the MS5837 and the IMU setup; call on every wake. */
void sense_poll(sense_t *s, uint32_t now_ms, bool autocfg);

/* True when the IMU's last angle packet is at most max_age_ms old. */
bool sense_imu_ok(const sense_t *s, uint32_t now_ms, uint32_t max_age_ms);

#endif /* SUR_SENSE_H */
