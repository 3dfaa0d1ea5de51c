/*
 * slot.h - atomic records in EEPROM: two slots, a header written last.
 *
 * A record (the mission, the parameters) lives in one of two fixed EEPROM regions, A and B.
 * A writer invalidates the older slot (its magic byte to 0), streams the data into it, and
 * queues the new header (generation + 1, the data's CRC, the header's own CRC) last, with
 * the magic byte after the other seven (slot_hdr_queue). The EEPROM programs the queue in
 * order, so a reset at any byte leaves the newer valid slot whole: until the magic byte is
 * programmed the slot is invalid (the old record stays current), and everything else of the
 * new record is complete before it. A torn magic byte (reset while it was programmed) reads
 * as 0x00..0xFF: any value but the magic keeps the old record; the magic itself can only
 * appear with the new record complete. Generations compare with wrap-around (slot_pick).
 *
 * CRCs are CRC-16/MCRF4XX, the MAVLink checksum (crc_accumulate of checksum.h).
 */
#ifndef SUR_SLOT_H
#define SUR_SLOT_H

#include <stdbool.h>
#include <stdint.h>

#define SLOT_HDR_BYTES 8u

typedef struct {
    uint8_t magic;     /* record kind; 0 marks an invalidated slot */
    uint8_t gen;       /* generation, compared with wrap-around */
    uint16_t count;    /* number of entries in the data */
    uint16_t data_crc; /* CRC of the data bytes */
} slot_hdr_t;

/* CRC-16/MCRF4XX of n bytes, continuing from crc (start with SLOT_CRC_INIT). */
#define SLOT_CRC_INIT 0xFFFFu
uint16_t slot_crc(uint16_t crc, const uint8_t *p, uint16_t n);

/* Serialises a header with its own CRC into 8 bytes. */
void slot_hdr_encode(const slot_hdr_t *h, uint8_t out[SLOT_HDR_BYTES]);

/* Queues the header for the slot at addr: bytes 1..7, then the magic byte 0 last. All or
 * nothing: HAL_OK, or -HAL_ENOSPC when the EEPROM queue lacks room for the 8 bytes. */
int slot_hdr_queue(uint16_t addr, const slot_hdr_t *h);

/* Reads the header at addr; true when magic matches and its CRC holds. */
bool slot_hdr_read(uint16_t addr, uint8_t magic, slot_hdr_t *h);

/* CRC of n data bytes read back from EEPROM at addr. */
uint16_t slot_crc_eeprom(uint16_t addr, uint16_t n);

/* The slot (0 or 1) with the newer valid record, or -1 when neither is valid. */
int slot_pick(bool valid_a, uint8_t gen_a, bool valid_b, uint8_t gen_b);

#endif /* SUR_SLOT_H */
