/* protocol.h - the HIL wire protocol (see PROTOCOL.md): frames, CRC-32, COBS,
 * the interface hash. Plain C99, no I/O; shared by the proxy FMU and hil-target. */
#ifndef HIL_PROTOCOL_H
#define HIL_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "mac.h"

#define HIL_MAGIC       0x4856u /* bytes 'V' 'H' on the wire */
#define HIL_VERSION     1u      /* of the handshake frames (HELLO, WELCOME) and of old targets */
#define HIL_VERSION_MAX 4u      /* the best-predicted compact frames (PROTOCOL.md, "Version 4") */
#define HIL_V2_TAG      0xC0u   /* version 2: the first byte is 0xC0 + type (version 1: 'V') */
#define HIL_V3_TAG      0xD0u   /* version 3: 0xD0 + type */
#define HIL_V4_TAG      0xE0u   /* version 4: 0xE0 + type */
#define HIL_PREDICT_MAX 64u     /* versions 3, 4: the places predicted from the exchanges before */
#define HIL_HISTORY     4u      /* the exchanges before a base kept to predict (version 3 uses 2) */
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
#define HIL_FLAG_AHEAD                                                                             \
    0x40u /* OUTPUTS (version 2): then step from t by h ahead of the proxy's doStep; the reply's  \
             ahead_status is that step's status (PROTOCOL.md, "Steps ahead") */
#define HIL_FLAG_KEEP                                                                              \
    0x01u /* requests (version 2): the step ahead made by request keep_seq (its low 8 bits) was \
             taken by the proxy's doStep: keep it; without: the target undoes an open one */
#define HIL_FLAG_V2 0x80u /* HELLO: the proxy speaks version 2; WELCOME: this session does */
#define HIL_FLAG_N_BASE                                                                            \
    0x80u /* version 3 frames (never a HELLO or WELCOME): n is not sent, it is the base's */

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
    uint8_t version;             /* 2..4: encode as version 2..4 (0 or 1: version 1); set by decode */
    uint8_t base;                /* version 2: values, time and h are relative to the base */
    uint8_t base_id;             /* decoded: the low 8 bits of the base's request */
    uint8_t keep_seq;            /* requests with KEEP: low 8 bits of the step ahead's request */
    uint8_t ahead_status;        /* replies with AHEAD: the status of the step ahead */
    double ahead_t;              /* OUTPUTS with AHEAD: the step's start (the master's next t) */
} HilFrame;

/* Version 2's base: the last exchange of inputs and outputs both ends hold
 * (PROTOCOL.md). A frame with base set sends only how its values differ from
 * these, and omits a time or h equal to the base's. */
/* Values that move in whole quanta (an encoder's counts): version 2 may send
 * such a value as its number of quanta. at: the values' places, ascending;
 * q: the quantum there (> 0). Both ends compute it from the same parameters. */
#define HIL_QUANTA_MAX 16u
#define HIL_RELATIONS_MAX 16u
typedef struct {
    size_t n;
    uint16_t at[HIL_QUANTA_MAX];
    double q[HIL_QUANTA_MAX];
} HilQuanta;

/* Version 4: outputs that the model defines from the inputs of the same exchange
 * (model.toml `wire_relation`): at place at among the outputs sent, the prediction is
 * input a minus input b (b HIL_NO_INPUT: input a). */
#define HIL_NO_INPUT 0xFFFFu
typedef struct {
    size_t n;
    uint16_t at[HIL_RELATIONS_MAX], a[HIL_RELATIONS_MAX], b[HIL_RELATIONS_MAX];
} HilRelations;

typedef struct HilBase {
    const double *values; /* NULL: no base */
    size_t n;
    double time, h;
    uint32_t seq;                /* the request of that exchange: frames name it (low 8 bits) */
    const struct HilBase *older; /* decoding: another base the frame may name, or NULL */
    const HilQuanta *quanta;     /* of the frames' values, base or not (NULL: none); decoding
                                    takes those of the first base in the chain */
    /* version 3: the values of the exchange this base's request named as its base, and of
     * the one that one named (NULL: none), at the first HIL_PREDICT_MAX places; with
     * values they predict the next value (PROTOCOL.md, "Version 3") */
    const double *prev[HIL_HISTORY]; /* version 4 uses all four */
    /* decoding a version 3 reply with LAST (its base is its request's): the request whose
     * reply refers to this base (0: any); the first base in the chain that answers the
     * reply's sequence number is taken, else the first one */
    uint32_t answers;
    /* version 4, replies: the relations of the outputs, and the inputs of the request
     * this reply answers, which they are computed from (NULL: none) */
    const HilRelations *relations;
    const double *inputs;
} HilBase;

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
    HIL_DECODE_NEEDS_KEY, /* the frame carries a MAC and this end has no key */
    HIL_DECODE_BASE,     /* version 2: relative to a base this end does not hold */
    HIL_DECODE_QUANTUM   /* version 2: a count of quanta for a value this end has no quantum for */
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
/* Version 2 and 3 (compact; f->version): the same with the base the values refer to
 * (NULL: none). Decoding reads either by the first byte. */
size_t hil_encode_v2(const HilFrame *f, const HilBase *base, const HilKey *key, uint8_t *out,
                     size_t cap);
HilDecode hil_decode_v2(const uint8_t *in, size_t n, const HilKey *key, const HilBase *base,
                        HilFrame *f);
/* Either version, by f->version / by the first byte (base: used by version 2 only). */
size_t hil_encode_any(const HilFrame *f, const HilBase *base, const HilKey *key, uint8_t *out,
                      size_t cap);
HilDecode hil_decode_any(const uint8_t *in, size_t n, const HilKey *key, const HilBase *base,
                         HilFrame *f);

/* 1 for the decode errors that say the MAC is missing, wrong or unexpected. */
int hil_decode_is_auth(HilDecode e);
const char *hil_decode_error(HilDecode e);

/* Whether a frame is of this session: version 2 and 3 frames carry its low 16 bits
 * (the targets pick ids whose low 16 bits are not 0 and not the last id's). */
static inline int hil_session_is(const HilFrame *f, uint32_t session) {
    return f->version >= 2 ? (f->session & 0xFFFFu) == (session & 0xFFFFu) : f->session == session;
}

/* Versions 3 and 4: the history of an exchange made on a base (values, its history
 * prev and its depth, the number of prev rows that hold; values NULL: made without a
 * base). The base's values become out[0], its prev[0] out[1], and so on (the first
 * HIL_PREDICT_MAX of n); *out_depth = how many of them hold. out may be prev. */
typedef double HilHistory[HIL_HISTORY][HIL_PREDICT_MAX];
void hil_history_push(const double *values, HilHistory prev, int depth, size_t n,
                      HilHistory out, int *out_depth);

/* The version of the session a HELLO asks for, of a target that speaks 1 to
 * highest (HIL_VERSION_MAX; less to play an older target): the proxy's range is in its
 * values [lowest, highest] (none: version 1 only; the flag V2 alone: 1 to 2).
 * Sets the WELCOME's flag V2 for version 2 and 3, and for 3 its one value 3;
 * when the ranges do not meet, sets its status to Error and its text to both
 * ranges, and returns 0. */
int hil_hello_version(const HilFrame *hello, HilFrame *welcome, int highest);
/* The version of the session a WELCOME opens, for a proxy that offered up to highest. */
int hil_welcome_version(const HilFrame *welcome, int highest);

/* COBS: encode n bytes into out (no delimiter added); returns the size or 0
 * when cap is too small. decode returns the size or 0 on a malformed input. */
size_t hil_cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);
size_t hil_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

/* FNV-1a 64 over bytes, chained: start with HIL_HASH_INIT. */
#define HIL_HASH_INIT 0xcbf29ce484222325ull
uint64_t hil_hash_bytes(uint64_t h, const void *data, size_t n);

#endif
