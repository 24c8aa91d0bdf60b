/* protocol.h - the HIL wire protocol (see PROTOCOL.md): frames, CRC-32, COBS,
 * the interface hash. Plain C99, no I/O; shared by the proxy FMU and hil-target. */
#ifndef HIL_PROTOCOL_H
#define HIL_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "mac.h"

#define HIL_MAGIC       0x4856u /* bytes 'V' 'H' on the wire */
#define HIL_VERSION     1u
#define HIL_HEADER_SIZE 32u
#define HIL_MAX_VALUES  256u
#define HIL_MAX_TEXT    1024u
#define HIL_MAX_FRAME   (HIL_HEADER_SIZE + 8u * HIL_MAX_VALUES + 2u + HIL_MAX_TEXT + 4u + HIL_MAC_SIZE)
/* COBS adds one byte per 254 plus the code byte; +1 for the 0x00 delimiter. */
#define HIL_MAX_COBS (HIL_MAX_FRAME + HIL_MAX_FRAME / 254u + 2u)

typedef enum {
    HIL_HELLO = 1,   /* proxy -> target: arg = interface hash, text = controller name */
    HIL_WELCOME = 2, /* target -> proxy: arg = its hash, session = new id, text = its name */
    HIL_CONFIG = 3,  /* parameters (numbers) + safe output values; strings in text */
    HIL_INIT = 4,    /* time = t0, values = inputs */
    HIL_OUTPUTS = 5, /* time = t, values = inputs */
    HIL_STEP = 6,    /* time = t, arg = h, values = inputs */
    HIL_REPLY = 7    /* target -> proxy: status, values = outputs, text = message */
} HilType;

/* flags of a REPLY */
#define HIL_FLAG_NO_SESSION  0x01u /* the target does not know this session: handshake again */
#define HIL_FLAG_WATCHDOG    0x02u /* the target's watchdog tripped since the last frame */
#define HIL_FLAG_HAS_OUTPUTS 0x04u
#define HIL_FLAG_PIPELINED                                                                         \
    0x08u /* STEP request: reply with the outputs at t (these inputs, before the step) */
#define HIL_FLAG_MAC  0x10u /* the frame ends with a MAC (mac.h) after its CRC */
#define HIL_FLAG_BUSY 0x20u /* WELCOME: refused, another proxy's session is running */

typedef struct {
    uint8_t type;
    uint8_t status; /* replies: FMU status 0 ok .. 4 fatal */
    uint8_t flags;
    uint32_t session;
    uint32_t seq;
    double time;
    double h;      /* STEP: step size */
    uint64_t hash; /* HELLO, WELCOME: interface hash (same 8 bytes as h) */
    uint16_t n_values;
    double values[HIL_MAX_VALUES];
    uint16_t text_len;
    char text[HIL_MAX_TEXT + 1]; /* NUL-terminated copy; may hold inner NULs (CONFIG) */
} HilFrame;

typedef enum {
    HIL_DECODE_OK = 0,
    HIL_DECODE_SHORT, /* shorter than a header + CRC */
    HIL_DECODE_CRC,   /* CRC-32 mismatch */
    HIL_DECODE_MAGIC,
    HIL_DECODE_VERSION,
    HIL_DECODE_LENGTH, /* counts disagree with the size */
    HIL_DECODE_TYPE,
    HIL_DECODE_NO_MAC,  /* this end has a key and the frame carries no MAC */
    HIL_DECODE_MAC,     /* the MAC is wrong: another key, or the frame was altered */
    HIL_DECODE_NEEDS_KEY /* the frame carries a MAC and this end has no key */
} HilDecode;

uint32_t hil_crc32(const uint8_t *data, size_t n);

/* Frame <-> bytes. encode returns the size written (<= HIL_MAX_FRAME), 0 if
 * the frame does not fit. */
size_t hil_encode(const HilFrame *f, uint8_t *out, size_t cap);
HilDecode hil_decode(const uint8_t *in, size_t n, HilFrame *f);
/* The same with a key (NULL or key->n == 0: none, as above). With a key, the
 * frame gets the flag MAC and the MAC of all its bytes after the CRC; decode
 * takes only frames whose MAC is right. */
size_t hil_encode_keyed(const HilFrame *f, const HilKey *key, uint8_t *out, size_t cap);
HilDecode hil_decode_keyed(const uint8_t *in, size_t n, const HilKey *key, HilFrame *f);
/* 1 for the decode errors that say the MAC is missing, wrong or unexpected. */
int hil_decode_is_auth(HilDecode e);
const char *hil_decode_error(HilDecode e);

/* COBS: encode n bytes into out (no delimiter added); returns the size or 0
 * when cap is too small. decode returns the size or 0 on a malformed input. */
size_t hil_cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);
size_t hil_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

/* FNV-1a 64 over bytes, chained: start with HIL_HASH_INIT. */
#define HIL_HASH_INIT 0xcbf29ce484222325ull
uint64_t hil_hash_bytes(uint64_t h, const void *data, size_t n);

#endif
