/*
 * jy901.h - the WitMotion JY901 9-axis IMU on a UART: its 0x55 packet stream in, body-frame
 * measurements out, and the commands that configure it (SENSORS.md).
 *
 * Packet: 0x55, TYPE, D0..D7, SUM (low 8 bits of the sum of the first 10 bytes); data are
 * little-endian int16. 0x51 acceleration raw/32768*16 g, 0x52 rate raw/32768*2000 deg/s,
 * 0x53 angle raw/32768*180 deg (roll, pitch, yaw; Z-Y-X). Other types are checked and
 * skipped. After garbage or a bad checksum the parser resynchronises on the next 0x55 that
 * starts a packet whose checksum holds (it re-scans the bytes it had taken).
 *
 * Mounting (the one place it is written down): the board sits with its X axis forward, Y
 * to the left and Z up (FLU). The body frame B is FRD (x forward, y right, z down), so
 * B = diag(1, -1, -1) * board: rates (p, -q, -r), specific force (ax, -ay, -az), and the
 * board's Z-Y-X Euler angles give roll_B = roll, pitch_B = -pitch, yaw_B = -yaw (yaw is
 * relative to the heading at the IMU's power-on in its 6-axis mode).
 */
#ifndef SUR_JY901_H
#define SUR_JY901_H

#include <stdbool.h>
#include <stdint.h>

#define JY901_PACKET_LEN 11u

enum {
    JY901_GOT_ACCEL = 0x01,
    JY901_GOT_RATE = 0x02,
    JY901_GOT_ANGLE = 0x04,
};

typedef struct {
    uint8_t buf[JY901_PACKET_LEN];
    uint8_t n;                 /* bytes of the packet being assembled */
    float accel_mps2[3];       /* specific force in B */
    float rate_rps[3];         /* angular rate in B */
    float euler_rad[3];        /* roll, pitch, yaw of B (yaw from the power-on heading) */
    float temp_c;
    uint16_t good, bad;        /* packets accepted, checksum failures */
} jy901_t;

void jy901_init(jy901_t *j);

/* Feeds received bytes; returns the JY901_GOT_* bits of the packets completed by them. */
uint8_t jy901_feed(jy901_t *j, const uint8_t *data, uint8_t n);

/* Configuration commands (SENSORS.md), each 5 bytes into out: unlock, output rate (code
 * 0x08 = 50 Hz), baud (code 0x04 = 38400), output content (acc + gyro + angle), save. */
#define JY901_CMD_LEN 5u
#define JY901_SETUP_CMDS 5u
void jy901_setup_cmd(uint8_t i, uint8_t out[JY901_CMD_LEN]);

#endif /* SUR_JY901_H */
