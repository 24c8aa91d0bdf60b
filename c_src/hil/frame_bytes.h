/* frame_bytes.h - what protocol.c (version 1 frames, CRC, COBS) and compact.c (versions 2
 * to 4) share: little-endian fields and the bits of a double, the CRC of a short frame, the
 * CRC and MAC checks. Private to the protocol's sources. */
#ifndef HIL_FRAME_BYTES_H
#define HIL_FRAME_BYTES_H

#include <string.h>

#include "protocol.h"

static inline void put_u16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void put_u32(uint8_t *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static inline void put_u64(uint8_t *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static inline uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static inline uint32_t get_u32(const uint8_t *p) {
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static inline uint64_t get_u64(const uint8_t *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static inline uint64_t bits_of(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static inline double double_of(uint64_t u) {
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* Version 4's short frames: the CRC-32 of the whole sequence number (4 bytes, little-endian)
 * followed by the frame's bytes, so that the number the frame leaves out is checked too. */
uint32_t hil_crc32_seq(uint32_t seq, const uint8_t *data, size_t n);

/* A frame of *n bytes: its CRC, and with a key its MAC (then taken off *n); flags_at: where
 * its flags byte is, min: its least length. */
HilDecode hil_frame_integrity(const uint8_t *in, size_t *n, const HilKey *key, size_t flags_at,
                              size_t min);

#endif
