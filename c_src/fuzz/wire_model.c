/* wire_model.c - see wire_model.h. Bitwise CRC (no table) and byte-by-byte
 * little-endian fields, on purpose unlike protocol.c. */
#include <string.h>

#include "blake2.h"
#include "wire_model.h"

static uint8_t wm_key[32];
static size_t wm_key_n;

void wm_set_key(const uint8_t *key, size_t n) {
    memcpy(wm_key, key, n);
    wm_key_n = n;
}

static void tag_of(const uint8_t *p, size_t n, uint8_t *tag) {
    blake2s(tag, WM_MAC, p, n, wm_key, wm_key_n);
}

uint32_t wm_crc32(const uint8_t *p, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static uint64_t le(const uint8_t *p, int bytes) {
    uint64_t x = 0;
    for (int i = bytes - 1; i >= 0; i--) x = (x << 8) | p[i];
    return x;
}

static void put(uint8_t *p, uint64_t x, int bytes) {
    for (int i = 0; i < bytes; i++) p[i] = (uint8_t)(x >> (8 * i));
}

int wm_parse(const uint8_t *p, size_t n, WmFrame *f) {
    if (n < WM_HEADER + 6u || n > WM_MAX_FRAME) return 0;
    if (wm_key_n) {
        uint8_t tag[WM_MAC];
        if (n < WM_HEADER + 6u + WM_MAC) return 0;
        n -= WM_MAC;
        tag_of(p, n, tag);
        if (memcmp(tag, p + n, WM_MAC) != 0 || !(p[5] & WM_FLAG_MAC)) return 0;
    } else if (p[5] & WM_FLAG_MAC) {
        return 0;
    }
    if (wm_crc32(p, n - 4) != (uint32_t)le(p + n - 4, 4)) return 0;
    if (p[0] != 'V' || p[1] != 'H' || p[2] != 1 || p[3] < 1 || p[3] > 7) return 0;
    unsigned nv = (unsigned)le(p + 6, 2);
    if (nv > WM_MAX_VALUES || n < WM_HEADER + 8u * nv + 6u) return 0;
    unsigned tl = (unsigned)le(p + WM_HEADER + 8u * nv, 2);
    if (tl > WM_MAX_TEXT || n != WM_HEADER + 8u * nv + 2u + tl + 4u) return 0;
    f->type = p[3];
    f->status = p[4];
    f->flags = p[5];
    f->n_values = nv;
    f->session = (uint32_t)le(p + 8, 4);
    f->seq = (uint32_t)le(p + 12, 4);
    f->time_bits = le(p + 16, 8);
    f->h_bits = le(p + 24, 8);
    for (unsigned i = 0; i < nv; i++) {
        uint64_t b = le(p + WM_HEADER + 8u * i, 8);
        memcpy(&f->values[i], &b, 8);
    }
    f->text_len = tl;
    memcpy(f->text, p + WM_HEADER + 8u * nv + 2u, tl);
    return 1;
}

size_t wm_build(const WmFrame *f, uint8_t *out) {
    out[0] = 'V';
    out[1] = 'H';
    out[2] = 1;
    out[3] = (uint8_t)f->type;
    out[4] = (uint8_t)f->status;
    out[5] = (uint8_t)(wm_key_n ? f->flags | WM_FLAG_MAC : f->flags & ~WM_FLAG_MAC);
    put(out + 6, f->n_values, 2);
    put(out + 8, f->session, 4);
    put(out + 12, f->seq, 4);
    put(out + 16, f->time_bits, 8);
    put(out + 24, f->h_bits, 8);
    size_t at = WM_HEADER;
    for (unsigned i = 0; i < f->n_values; i++, at += 8) {
        uint64_t b;
        memcpy(&b, &f->values[i], 8);
        put(out + at, b, 8);
    }
    put(out + at, f->text_len, 2);
    memcpy(out + at + 2, f->text, f->text_len);
    at += 2u + f->text_len;
    put(out + at, wm_crc32(out, at), 4);
    at += 4;
    if (wm_key_n) tag_of(out, at, out + at);
    return at + (wm_key_n ? WM_MAC : 0u);
}

void wm_fix_crc(uint8_t *p, size_t n) {
    if (wm_key_n) {
        if (n < 4u + WM_MAC) return;
        n -= WM_MAC;
    }
    if (n >= 4) put(p + n - 4, wm_crc32(p, n - 4), 4);
    if (wm_key_n) tag_of(p, n, p + n);
}

size_t wm_cobs_encode(const uint8_t *in, size_t n, uint8_t *out) {
    size_t o = 1, code_at = 0;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
            continue;
        }
        out[o++] = in[i];
        if (++code == 0xFF) { /* 254 bytes without a zero: a block of its own */
            out[code_at] = code;
            code_at = o++;
            code = 1;
        }
    }
    out[code_at] = code;
    return o;
}

size_t wm_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap) {
    size_t o = 0;
    for (size_t i = 0; i < n;) {
        unsigned code = in[i++];
        if (code == 0 || i + code - 1 > n) return (size_t)-1;
        for (unsigned k = 1; k < code; k++) {
            if (in[i] == 0 || o == cap) return (size_t)-1;
            out[o++] = in[i++];
        }
        if (code < 0xFF && i < n) {
            if (o == cap) return (size_t)-1;
            out[o++] = 0;
        }
    }
    return o;
}
