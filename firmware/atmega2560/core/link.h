/*
 * link.h - one MAVLink 2 channel over one UART: frame parsing in, whole frames out.
 */
#ifndef SUR_LINK_H
#define SUR_LINK_H

#include <stdbool.h>
#include <stdint.h>
#include "mav.h"

typedef struct {
    mavlink_message_t rx;   /* frame being assembled */
    mavlink_status_t rx_st; /* parser state of this channel */
    uint16_t bad_frames;    /* frames of known messages that failed their CRC */
    uint8_t chan;           /* MAV_CHAN_* */
    uint8_t uart;           /* HAL_UART_* */
    uint32_t last_rx_ms;    /* when a byte was last taken */
} link_t;

/* A frame's bytes come back to back; a frame still open after LINK_GAP_MS without a byte
 * lost one, and would swallow the next frame: it is dropped. */
#define LINK_GAP_MS 50u

void link_init(link_t *l, uint8_t chan, uint8_t uart);

/* Parses received bytes until one whole frame is in *msg (returns true), no byte is left, or
 * LINK_RX_BYTES_PER_CALL bytes were taken (returns false; the rest waits for the next call:
 * a link at full line rate cannot hold the loop, parsing costs ~400 cycles a byte). *msg is
 * scratch unless true. */
#define LINK_RX_BYTES_PER_CALL 96u
bool link_recv(link_t *l, mavlink_message_t *msg);

/* Queues the frame of an already packed *msg if the UART has room for all of it; returns
 * false (and queues nothing) when it has not. */
bool link_send(const link_t *l, const mavlink_message_t *msg);

/* True when a message's target ids address this vehicle (0 = broadcast). */
static inline bool link_for_us(uint8_t target_system, uint8_t target_component)
{
    return (target_system == SUR_SYSID || target_system == 0)
        && (target_component == SUR_COMPID || target_component == MAV_COMP_ID_ALL);
}

/* Room check before packing: true when a frame with this payload length fits now (with the
 * 13-byte signature when the channel signs, sign.h). */
bool link_can_send(const link_t *l, uint8_t payload_len);

#endif /* SUR_LINK_H */
