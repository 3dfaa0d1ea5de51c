/*
 * mav.h - the generated MAVLink 2 C library (build/gen/c, from firmware/protocol/sur.xml),
 * configured for 8 KB of SRAM. Every core module includes MAVLink through this header only.
 *
 * - Payloads are capped at MAVLINK_MAX_PAYLOAD_LEN = 64 bytes: every message the firmware
 *   packs or accepts fits (checked in mav.c); longer frames are dropped by the parser.
 * - The channel status array (sequence numbers) is defined once, in mav.c, not per file.
 * - The CRC_EXTRA table holds only the messages the firmware receives, and lives in flash
 *   (mav.c); frames of other messages fail their CRC check and are ignored.
 * - Signing (sign.h): outgoing frames on a channel whose status has a signing state are
 *   signed by the generated helpers, with the SHA-256 of sha256.h (constants in flash) in
 *   place of mavlink_sha256.h; the parser keeps the signature of incoming frames, and
 *   sign.c checks it (the generated check, with its own stream table, is not compiled).
 */
#ifndef SUR_MAV_H
#define SUR_MAV_H

#include <stdint.h>

#define MAVLINK_COMM_NUM_BUFFERS 2
#define MAVLINK_MAX_PAYLOAD_LEN 64
#define MAVLINK_EXTERNAL_RX_STATUS 1
#define MAVLINK_GET_MSG_ENTRY 1
#define MAVLINK_NO_SIGNATURE_CHECK 1
#define MAVLINK_NO_CONVERSION_HELPERS 1
#define MAVLINK_SEPARATE_HELPERS 1 /* the helpers once, in mav.c, not a static copy per file */

#define HAVE_MAVLINK_SHA256 1
#include "sha256.h"
#include "mavlink_types.h"

extern mavlink_status_t m_mavlink_status[MAVLINK_COMM_NUM_BUFFERS];
const mavlink_msg_entry_t *mavlink_get_msg_entry(uint32_t msgid);

#include "sur/mavlink.h"
#include "checksum.h" /* crc_accumulate (mavlink_helpers.h brings it only to mav.c) */

enum {
    MAV_CHAN_HOST = MAVLINK_COMM_0,
    MAV_CHAN_CAMERA = MAVLINK_COMM_1,
};

/* This vehicle on the wire. */
#define SUR_SYSID 1u
#define SUR_COMPID MAV_COMP_ID_AUTOPILOT1

#endif /* SUR_MAV_H */
