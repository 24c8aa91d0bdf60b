/* protocol.c - version 1 frames, CRC-32, COBS, the interface hash and the versions'
 * negotiation of PROTOCOL.md; versions 2 to 4 are in compact.c.
 * Every multi-byte field is little-endian, whatever the host. */
#include <stdio.h>
#include <string.h>

#include "frame_bytes.h"

/* CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, init and final xor ~0):
 * bitwise, so no table to get wrong; frames are small. */
static uint32_t crc32_run(uint32_t crc, const uint8_t *data, size_t n) {
    for (size_t i = 0; i < n; i++) {
        crc ^= data[i];
        for (int b = 0; b < 8; b++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return crc;
}

uint32_t hil_crc32(const uint8_t *data, size_t n) { return ~crc32_run(0xFFFFFFFFu, data, n); }

uint32_t hil_crc32_seq(uint32_t seq, const uint8_t *data, size_t n) {
    const uint8_t s[4] = {(uint8_t)seq, (uint8_t)(seq >> 8), (uint8_t)(seq >> 16), (uint8_t)(seq >> 24)};
    return ~crc32_run(crc32_run(0xFFFFFFFFu, s, 4), data, n);
}

static int uses_hash(uint8_t type) { return type == HIL_HELLO || type == HIL_WELCOME; }

/* Layout (PROTOCOL.md): magic u16, version u8, type u8, status u8, flags u8,
 * n_values u16, session u32, seq u32, time f64, h-or-hash 8 bytes,
 * values f64 x n, text_len u16, text, crc32 u32. */
size_t hil_encode_keyed(const HilFrame *f, const HilKey *key, uint8_t *out, size_t cap) {
    int keyed = key && key->n > 0;
    if (f->n_values > HIL_MAX_VALUES || f->text_len > HIL_MAX_TEXT) return 0;
    size_t size = HIL_HEADER_SIZE + 8u * f->n_values + 2u + f->text_len + 4u;
    if (size + (keyed ? HIL_MAC_SIZE : 0u) > cap) return 0;
    put_u16(out, HIL_MAGIC);
    out[2] = HIL_VERSION;
    out[3] = f->type;
    out[4] = f->status;
    out[5] = (uint8_t)(keyed ? f->flags | HIL_FLAG_MAC : f->flags & ~HIL_FLAG_MAC);
    put_u16(out + 6, f->n_values);
    put_u32(out + 8, f->session);
    put_u32(out + 12, f->seq);
    put_u64(out + 16, bits_of(f->time));
    put_u64(out + 24, uses_hash(f->type) ? f->hash : bits_of(f->h));
    uint8_t *p = out + HIL_HEADER_SIZE;
    for (uint16_t i = 0; i < f->n_values; i++, p += 8) put_u64(p, bits_of(f->values[i]));
    put_u16(p, f->text_len);
    p += 2;
    memcpy(p, f->text, f->text_len);
    p += f->text_len;
    put_u32(p, hil_crc32(out, (size_t)(p - out)));
    if (!keyed) return size;
    hil_mac(key, out, size, out + size);
    return size + HIL_MAC_SIZE;
}

size_t hil_encode(const HilFrame *f, uint8_t *out, size_t cap) {
    return hil_encode_keyed(f, NULL, out, cap);
}

#define MIN_FRAME (HIL_HEADER_SIZE + 2u + 4u)

static int crc_ok(const uint8_t *in, size_t n, size_t min) {
    return n >= min && hil_crc32(in, n - 4u) == get_u32(in + n - 4u);
}

/* The fields of a frame of n bytes whose CRC (and MAC) passed. */
static HilDecode parse(const uint8_t *in, size_t n, HilFrame *f) {
    if (get_u16(in) != HIL_MAGIC) return HIL_DECODE_MAGIC;
    if (in[2] != HIL_VERSION) return HIL_DECODE_VERSION;
    if (in[3] < HIL_HELLO || in[3] > HIL_REPLY) return HIL_DECODE_TYPE;
    uint16_t nv = get_u16(in + 6);
    if (nv > HIL_MAX_VALUES || n < HIL_HEADER_SIZE + 8u * nv + 2u + 4u) return HIL_DECODE_LENGTH;
    const uint8_t *p = in + HIL_HEADER_SIZE + 8u * nv;
    uint16_t tl = get_u16(p);
    if (tl > HIL_MAX_TEXT || n != HIL_HEADER_SIZE + 8u * nv + 2u + tl + 4u)
        return HIL_DECODE_LENGTH;
    f->type = in[3];
    f->status = in[4];
    f->flags = in[5];
    f->n_values = nv;
    f->session = get_u32(in + 8);
    f->seq = get_u32(in + 12);
    f->time = double_of(get_u64(in + 16));
    f->hash = get_u64(in + 24);
    f->h = double_of(f->hash);
    for (uint16_t i = 0; i < nv; i++)
        f->values[i] = double_of(get_u64(in + HIL_HEADER_SIZE + 8u * i));
    f->text_len = tl;
    memcpy(f->text, p + 2, tl);
    f->text[tl] = '\0';
    return HIL_DECODE_OK;
}

/* CRC first, so that line noise counts as corruption; then the MAC, which
 * only a holder of the key can make (the CRC anyone can). flags_at: where the
 * version's flags byte is; min: its shortest frame. On success *n loses the MAC. */
HilDecode hil_frame_integrity(const uint8_t *in, size_t *n, const HilKey *key, size_t flags_at,
                              size_t min) {
    if (!key || key->n == 0) {
        if (*n >= min + HIL_MAC_SIZE && (in[flags_at] & HIL_FLAG_MAC) &&
            crc_ok(in, *n - HIL_MAC_SIZE, min))
            return HIL_DECODE_NEEDS_KEY;
        if (*n < min) return HIL_DECODE_SHORT;
        if (!crc_ok(in, *n, min)) return HIL_DECODE_CRC;
        if (in[flags_at] & HIL_FLAG_MAC) return HIL_DECODE_NEEDS_KEY;
        return HIL_DECODE_OK;
    }
    if (crc_ok(in, *n, min) && !(in[flags_at] & HIL_FLAG_MAC)) return HIL_DECODE_NO_MAC;
    if (*n < min + HIL_MAC_SIZE) return HIL_DECODE_SHORT;
    *n -= HIL_MAC_SIZE;
    if (!crc_ok(in, *n, min)) return HIL_DECODE_CRC;
    if (!hil_mac_ok(key, in, *n, in + *n)) return HIL_DECODE_MAC;
    if (!(in[flags_at] & HIL_FLAG_MAC)) return HIL_DECODE_NO_MAC;
    return HIL_DECODE_OK;
}

HilDecode hil_decode_keyed(const uint8_t *in, size_t n, const HilKey *key, HilFrame *f) {
    HilDecode e = hil_frame_integrity(in, &n, key, 5, MIN_FRAME);
    if (e != HIL_DECODE_OK) return e;
    e = parse(in, n, f);
    if (e == HIL_DECODE_OK) f->version = 1, f->base = 0, f->keep_seq = f->ahead_status = 0;
    return e;
}

HilDecode hil_decode(const uint8_t *in, size_t n, HilFrame *f) {
    return hil_decode_keyed(in, n, NULL, f);
}

int hil_decode_is_auth(HilDecode e) {
    return e == HIL_DECODE_NO_MAC || e == HIL_DECODE_MAC || e == HIL_DECODE_NEEDS_KEY;
}

const char *hil_decode_error(HilDecode e) {
    switch (e) {
    case HIL_DECODE_OK: return "ok";
    case HIL_DECODE_SHORT: return "shorter than a frame";
    case HIL_DECODE_CRC: return "CRC-32 mismatch";
    case HIL_DECODE_MAGIC: return "not a HIL frame (magic)";
    case HIL_DECODE_VERSION: return "protocol version differs";
    case HIL_DECODE_LENGTH: return "lengths disagree with the frame size";
    case HIL_DECODE_TYPE: return "unknown frame type";
    case HIL_DECODE_NO_MAC: return "no MAC (this end has a key: the sender needs the same key)";
    case HIL_DECODE_MAC: return "MAC mismatch (another key, or the frame was altered)";
    case HIL_DECODE_NEEDS_KEY: return "the frame carries a MAC and this end has no key";
    case HIL_DECODE_BASE: return "version 2 frame relative to an exchange this end does not hold";
    case HIL_DECODE_QUANTUM:
        return "version 2 count of quanta for a value without a quantum here (interfaces differ)";
    }
    return "?";
}

int hil_hello_version(const HilFrame *hello, HilFrame *welcome, int highest) {
    double lo = hello->n_values >= 1 ? hello->values[0] : 1.0;
    double hi = hello->n_values >= 2 ? hello->values[1] : (hello->flags & HIL_FLAG_V2) ? 2.0 : 1.0;
    int v = hi >= highest ? highest : hi >= 1.0 ? (int)hi : 0;
    if (v < 1 || (double)v < lo) {
        welcome->status = 3;
        welcome->text_len = (uint16_t)snprintf(
            welcome->text, sizeof welcome->text,
            "protocol versions differ: the proxy speaks %.0f to %.0f, this target %u to %d", lo,
            hi, HIL_VERSION, highest);
        return 0;
    }
    if (v >= 2) welcome->flags |= HIL_FLAG_V2;
    if (v >= 3) welcome->values[welcome->n_values++] = (double)v; /* a version 2 WELCOME has none */
    return v;
}

int hil_welcome_version(const HilFrame *welcome, int highest) {
    if (!(welcome->flags & HIL_FLAG_V2) || highest < 2) return 1;
    double w = welcome->n_values >= 1 ? welcome->values[0] : 2.0;
    int v = w >= 3.0 && w <= (double)HIL_VERSION_MAX ? (int)w : w > (double)HIL_VERSION_MAX ? 99 : 2;
    return v <= highest ? v : 0; /* 0: the target chose a version not offered */
}

void hil_history_push(const double *values, HilHistory prev, int depth, size_t n,
                      HilHistory out, int *out_depth) {
    size_t m = n < HIL_PREDICT_MAX ? n : HIL_PREDICT_MAX;
    if (!values) {
        *out_depth = 0;
        return;
    }
    int d = depth < (int)HIL_HISTORY - 1 ? depth : (int)HIL_HISTORY - 1;
    for (int k = d; k >= 1; k--) memmove(out[k], prev[k - 1], m * sizeof(double));
    memmove(out[0], values, m * sizeof(double));
    *out_depth = d + 1;
}

/* COBS (Cheshire & Baker 1999): every 0x00 is replaced by the distance to the
 * next one, so 0x00 can delimit frames on a byte stream. */
size_t hil_cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap) {
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    if (cap < 1) return 0;
    for (size_t i = 0; i < n; i++) {
        if (in[i] != 0) {
            if (o >= cap) return 0;
            out[o++] = in[i];
            code++;
        }
        if (in[i] == 0 || code == 0xFF) {
            out[code_at] = code;
            code = 1;
            code_at = o;
            if (o >= cap) return 0;
            o++;
        }
    }
    out[code_at] = code;
    return o;
}

size_t hil_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap) {
    size_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0 || i + code - 1u > n) return 0;
        for (uint8_t k = 1; k < code; k++) {
            if (in[i] == 0 || o >= cap) return 0;
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < n) {
            if (o >= cap) return 0;
            out[o++] = 0;
        }
    }
    return o;
}

uint64_t hil_hash_bytes(uint64_t h, const void *data, size_t n) {
    const uint8_t *p = data;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

size_t hil_encode_any(const HilFrame *f, const HilBase *base, const HilKey *key, uint8_t *out,
                      size_t cap) {
    return f->version >= 2 ? hil_encode_v2(f, base, key, out, cap)
                           : hil_encode_keyed(f, key, out, cap);
}

HilDecode hil_decode_any(const uint8_t *in, size_t n, const HilKey *key, const HilBase *base,
                         HilFrame *f) {
    if (n > 0 && ((in[0] & 0xF0u) == HIL_V2_TAG || (in[0] & 0xF0u) == HIL_V3_TAG ||
                  (in[0] & 0xF0u) == HIL_V4_TAG))
        return hil_decode_v2(in, n, key, base, f);
    return hil_decode_keyed(in, n, key, f);
}
