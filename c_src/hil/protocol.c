/* protocol.c - frames, CRC-32, COBS and the interface hash of PROTOCOL.md.
 * Every multi-byte field is little-endian, whatever the host. */
#include <string.h>

#include "protocol.h"

/* CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, init and final xor ~0):
 * bitwise, so no table to get wrong; frames are small. */
uint32_t hil_crc32(const uint8_t *data, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= data[i];
        for (int b = 0; b < 8; b++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static void put_u16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u64(uint8_t *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t get_u32(const uint8_t *p) {
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static uint64_t get_u64(const uint8_t *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static uint64_t bits_of(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static double double_of(uint64_t u) {
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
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

static int crc_ok(const uint8_t *in, size_t n) {
    return n >= MIN_FRAME && hil_crc32(in, n - 4u) == get_u32(in + n - 4u);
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
 * only a holder of the key can make (the CRC anyone can). */
HilDecode hil_decode_keyed(const uint8_t *in, size_t n, const HilKey *key, HilFrame *f) {
    if (!key || key->n == 0) {
        if (n >= MIN_FRAME + HIL_MAC_SIZE && (in[5] & HIL_FLAG_MAC) &&
            crc_ok(in, n - HIL_MAC_SIZE))
            return HIL_DECODE_NEEDS_KEY;
        if (n < MIN_FRAME) return HIL_DECODE_SHORT;
        if (!crc_ok(in, n)) return HIL_DECODE_CRC;
        if (in[5] & HIL_FLAG_MAC) return HIL_DECODE_NEEDS_KEY;
        return parse(in, n, f);
    }
    if (crc_ok(in, n) && !(in[5] & HIL_FLAG_MAC)) return HIL_DECODE_NO_MAC;
    if (n < MIN_FRAME + HIL_MAC_SIZE) return HIL_DECODE_SHORT;
    n -= HIL_MAC_SIZE;
    if (!crc_ok(in, n)) return HIL_DECODE_CRC;
    if (!hil_mac_ok(key, in, n, in + n)) return HIL_DECODE_MAC;
    if (!(in[5] & HIL_FLAG_MAC)) return HIL_DECODE_NO_MAC;
    return parse(in, n, f);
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
    }
    return "?";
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
