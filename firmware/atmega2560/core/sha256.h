/*
 * sha256.h - SHA-256 for MAVLink 2 signing, with the API of the generated library's
 * mavlink_sha256.h (mav.h sets HAVE_MAVLINK_SHA256, so the generated helpers sign and verify
 * with this one). Its round constants live in flash (SUR_FLASH): the generated version keeps
 * them in 256 bytes of RAM. A context hashes at most 65535 bytes (MAVLink hashes < 300).
 */
#ifndef SUR_SHA256_H
#define SUR_SHA256_H

#include <stdint.h>

typedef struct {
    uint32_t h[8];   /* the chaining state */
    uint8_t buf[64]; /* the block being filled */
    uint16_t total;  /* bytes hashed so far */
} mavlink_sha256_ctx;

void mavlink_sha256_init(mavlink_sha256_ctx *m);
void mavlink_sha256_update(mavlink_sha256_ctx *m, const void *v, uint32_t len);

/* Pads, finishes and writes the first 48 bits of the digest (what MAVLink signs with). */
void mavlink_sha256_final_48(mavlink_sha256_ctx *m, uint8_t result[6]);

/* The whole 32-byte digest (for tests against other implementations). */
void sha256_final(mavlink_sha256_ctx *m, uint8_t digest[32]);

#endif /* SUR_SHA256_H */
