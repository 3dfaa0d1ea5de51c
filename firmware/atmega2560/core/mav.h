/*
 * mav.h - the generated MAVLink 2 C library (build/gen/c, from firmware/protocol/sur.xml),
 * configured for 8 KB of SRAM. Every core module includes MAVLink through this header only.
 *
 * - Payloads are capped at MAVLINK_MAX_PAYLOAD_LEN = 64 bytes: every message the firmware
 *   packs or accepts fits (checked in mav.c); longer frames are dropped by the parser.
 * - The channel status array (sequence numbers) is defined once, in mav.c, not per file.
 * - The CRC_EXTRA table holds only the messages the firmware receives, and lives in flash
 *   (mav.c); frames of other messages fail their CRC check and are ignored.
 * - Signing is not used.
 */
#ifndef SUR_MAV_H
#define SUR_MAV_H

#include <stdint.h>

#define MAVLINK_COMM_NUM_BUFFERS 2
#define MAVLINK_MAX_PAYLOAD_LEN 64
#define MAVLINK_EXTERNAL_RX_STATUS 1
#define MAVLINK_GET_MSG_ENTRY 1
#define MAVLINK_NO_SIGN_PACKET 1
#define MAVLINK_NO_SIGNATURE_CHECK 1
#define MAVLINK_NO_CONVERSION_HELPERS 1

#include "mavlink_types.h"

extern mavlink_status_t m_mavlink_status[MAVLINK_COMM_NUM_BUFFERS];
const mavlink_msg_entry_t *mavlink_get_msg_entry(uint32_t msgid);

#include "sur/mavlink.h"

enum {
    MAV_CHAN_HOST = MAVLINK_COMM_0,
    MAV_CHAN_CAMERA = MAVLINK_COMM_1,
};

/* This vehicle on the wire. */
#define SUR_SYSID 1u
#define SUR_COMPID MAV_COMP_ID_AUTOPILOT1

#endif /* SUR_MAV_H */
