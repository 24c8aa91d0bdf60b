/* wire_model.h - the HIL wire format written again from c_src/hil/PROTOCOL.md,
 * apart from protocol.c, so that the fuzz drivers can say on their own which
 * bytes are a valid frame and which are not (and build frames to mutate). */
#ifndef FUZZ_WIRE_MODEL_H
#define FUZZ_WIRE_MODEL_H

#include <stddef.h>
#include <stdint.h>

#define WM_HEADER     32u
#define WM_MAX_VALUES 256u
#define WM_MAX_TEXT   1024u
#define WM_MAC        16u
#define WM_MAX_FRAME  (WM_HEADER + 8u * WM_MAX_VALUES + 2u + WM_MAX_TEXT + 4u + WM_MAC)
#define WM_FLAG_MAC   0x10u

typedef struct {
    unsigned type, status, flags, n_values, text_len;
    uint32_t session, seq;
    uint64_t time_bits, h_bits;
    double values[WM_MAX_VALUES];
    uint8_t text[WM_MAX_TEXT];
} WmFrame;

uint32_t wm_crc32(const uint8_t *p, size_t n);
/* The link's key (n = 0: none). With a key a valid frame has the flag MAC and
 * ends with the keyed BLAKE2s-128 of its bytes (the BLAKE2 reference code, the
 * library itself: protocol.c's use of it is what is checked); without one, a
 * frame with the flag MAC is not valid. */
void wm_set_key(const uint8_t *key, size_t n);
/* 1 when the n bytes are one valid frame (and then *f holds it), else 0. */
int wm_parse(const uint8_t *p, size_t n, WmFrame *f);
/* The bytes of f (with its CRC); returns their number. */
size_t wm_build(const WmFrame *f, uint8_t *out);
/* Recompute the CRC (and with a key the MAC) of a frame of n bytes in place
 * (for mutations meant to pass them: a key holder sending nonsense). */
void wm_fix_crc(uint8_t *p, size_t n);
/* COBS, Cheshire and Baker 1999: encode (no delimiter) / decode; decode
 * returns (size_t)-1 on a malformed input or one that does not fit cap. */
size_t wm_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
size_t wm_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

#endif
