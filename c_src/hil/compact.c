/* compact.c - the compact frames of protocol versions 2 to 4 (PROTOCOL.md, "Version 2" to
 * "Version 4"): values relative to a base, counts of quanta, predictions from the bases'
 * history. Every multi-byte field is little-endian, whatever the host. */
#include <math.h>
#include <string.h>

#include "frame_bytes.h"

/* ---- version 2: compact frames (PROTOCOL.md, "Version 2") ---------------- */

#define V2_FIXED    9u /* tag+type, flags, fields, seq u32, session u16 */
#define V2_MIN      (V2_FIXED + 1u + 4u)
#define V4_MIN      (V2_FIXED - 3u + 4u) /* a short sequence number, no values */
#define F_STATUS    0x07u
#define F_TIME      0x08u
#define F_H         0x10u
#define F_TA        0x20u /* OUTPUTS with AHEAD: the step's start differs from the time */
#define F_BASE      0x40u
#define F_TEXT      0x80u
#define V3_LAST     0x08u /* versions 3, 4: first byte: the references are implied (below) */

enum {
    E_SAME = 0, E_I8 = 1, E_I16 = 2, E_I32 = 3, E_F32 = 4, E_XOR1 = 5, E_XOR7 = 11,
    E_PRED = 4, /* version 4, in code 4's place: bit for bit the prediction, no bytes */
    E_Q16 = 12, E_Q24 = 13, /* k quanta, k in int16 / int24 */
    E_QD8 = 14,             /* the base's count of quanta + an int8 */
    E_F64 = 15
};

static size_t enc_size(int tag, int v4) {
    if (v4 && tag == E_PRED) return 0;
    switch (tag) {
    case E_SAME: return 0;
    case E_I8: return 1;
    case E_I16:
    case E_Q16: return 2;
    case E_Q24: return 3;
    case E_QD8: return 1;
    case E_I32:
    case E_F32: return 4;
    case E_F64: return 8;
    }
    return tag >= E_XOR1 && tag <= E_XOR7 ? (size_t)(tag - E_XOR1 + 1) : 0;
}

/* x as a whole number k of quanta q: k = x / q rounded, when |k| < 2^31. The
 * sender checks that k * q gives x back bit for bit, so nothing is rounded. */
static int count_of(double x, double q, int32_t *k) {
    double y = x / q;
    if (!(y > -2147483647.0 && y < 2147483647.0)) return 0;
    *k = (int32_t)floor(y + 0.5);
    return 1;
}

static double quanta_value(int32_t k, double q) { return (double)k * q; }

static int finite_value(double x) { return x - x == 0.0; }

/* The shortest encoding that gives back the same 64 bits: equal to the base
 * value, a small integer, a float32, the low bytes of the XOR with the base
 * value (a slowly moving value keeps its sign, exponent and leading mantissa
 * bytes), a number of quanta (q > 0: whole, or the base's count and a step),
 * or all 8 bytes. */
static int choose(double x, const double *ref, double q, const uint64_t *pred, int v4) {
    uint64_t u = bits_of(x);
    int best = E_F64;
    if (ref && u == bits_of(*ref)) return E_SAME;
    if (v4 && pred && u == *pred) return E_PRED;
    if (ref && !pred) {
        uint64_t d = u ^ bits_of(*ref);
        int k = 8;
        while (k > 1 && (d >> (8 * (k - 1))) == 0) k--;
        if (k < 8) best = E_XOR1 + k - 1;
    } else if (ref) { /* version 3: the residual to the prediction, as a signed integer */
        int64_t r = (int64_t)(u - *pred);
        int k = 1;
        while (k < 8 && !(r >= -((int64_t)1 << (8 * k - 1)) && r < ((int64_t)1 << (8 * k - 1)))) k++;
        if (k < 8) best = E_XOR1 + k - 1;
    }
    if (x >= -2147483648.0 && x <= 2147483647.0 && x == (double)(int32_t)x &&
        bits_of((double)(int32_t)x) == u) {
        int32_t i = (int32_t)x;
        int t = i >= -128 && i <= 127 ? E_I8 : i >= -32768 && i <= 32767 ? E_I16 : E_I32;
        if (enc_size(t, v4) < enc_size(best, v4)) best = t;
    }
    int32_t k, kr;
    if (q > 0.0 && enc_size(best, v4) > 1 && count_of(x, q, &k) && bits_of(quanta_value(k, q)) == u) {
        if (ref && count_of(*ref, q, &kr) && (int64_t)k - kr >= -128 && (int64_t)k - kr <= 127)
            return E_QD8;
        int t = k >= -32768 && k <= 32767 ? E_Q16 : k >= -8388608 && k <= 8388607 ? E_Q24 : E_F64;
        if (enc_size(t, v4) < enc_size(best, v4)) best = t;
    }
    if (!v4 && enc_size(best, v4) > 4 && bits_of((double)(float)x) == u) best = E_F32;
    return best;
}

static void put_value(uint8_t *p, int tag, double x, const double *ref, double q,
                      const uint64_t *pred, int v4) {
    uint64_t u = bits_of(x);
    int32_t k = 0, kr = 0;
    if (tag >= E_XOR1 && tag <= E_XOR7) u = pred ? u - *pred : u ^ bits_of(*ref);
    else if (tag == E_I8 || tag == E_I16 || tag == E_I32) u = (uint64_t)(int64_t)(int32_t)x;
    else if (tag == E_Q16 || tag == E_Q24) count_of(x, q, &k), u = (uint64_t)(int64_t)k;
    else if (tag == E_QD8) {
        count_of(x, q, &k), count_of(*ref, q, &kr);
        u = (uint64_t)((int64_t)k - kr);
    } else if (tag == E_F32 && !v4) {
        float g = (float)x;
        uint32_t v;
        memcpy(&v, &g, sizeof v);
        u = v;
    }
    for (size_t i = 0; i < enc_size(tag, v4); i++) p[i] = (uint8_t)(u >> (8 * i));
}

/* The value of an encoding; 0 when it cannot be read here (a count of quanta
 * without a quantum, or a base value that is no count). */
static int get_value(const uint8_t *p, int tag, const double *ref, double q,
                     const uint64_t *pred, int v4, double *x) {
    uint64_t u = 0;
    size_t n = enc_size(tag, v4);
    if (v4 && tag == E_PRED) {
        if (!pred) return 0;
        *x = double_of(*pred);
        return 1;
    }
    for (size_t i = n; i > 0; i--) u = (u << 8) | p[i - 1];
    int32_t kr;
    switch (tag) {
    case E_SAME: *x = *ref; return 1;
    case E_I8: *x = (double)(int8_t)(uint8_t)u; return 1;
    case E_I16: *x = (double)(int16_t)(uint16_t)u; return 1;
    case E_I32: *x = (double)(int32_t)(uint32_t)u; return 1;
    case E_F32: {
        uint32_t v = (uint32_t)u;
        float g;
        memcpy(&g, &v, sizeof g);
        *x = (double)g;
        return 1;
    }
    case E_Q16:
    case E_Q24: {
        int32_t k = tag == E_Q16 ? (int32_t)(int16_t)(uint16_t)u
                                 : (int32_t)(u & 0x800000u ? u | 0xFF000000u : u);
        if (!(q > 0.0)) return 0;
        *x = quanta_value(k, q);
        return finite_value(*x);
    }
    case E_QD8: {
        if (!(q > 0.0) || !count_of(*ref, q, &kr)) return 0;
        int64_t k = (int64_t)kr + (int8_t)(uint8_t)u;
        if (k < INT32_MIN || k > INT32_MAX) return 0;
        *x = quanta_value((int32_t)k, q);
        return finite_value(*x);
    }
    case E_F64: *x = double_of(u); return 1;
    }
    if (!pred) {
        *x = double_of(u ^ bits_of(*ref)); /* XOR */
        return 1;
    }
    if (u >> (8 * n - 1)) u |= ~(uint64_t)0 << (8 * n); /* the residual's sign */
    *x = double_of(*pred + u);
    return 1;
}

/* The quantum of value i (0: none), walking the ascending places with *at. */
static double quantum_at(const HilQuanta *qs, size_t i, size_t *at) {
    if (!qs) return 0.0;
    while (*at < qs->n && qs->at[*at] < i) (*at)++;
    return *at < qs->n && qs->at[*at] == i ? qs->q[*at] : 0.0;
}

static const double *ref_of(const HilBase *b, size_t i) {
    return b && b->values && i < b->n ? &b->values[i] : NULL;
}

static int same_bits(double a, double b) { return bits_of(a) == bits_of(b); }

/* The bytes of a residual as a signed integer (0 for none). */
static int residual_bytes(uint64_t r) {
    int64_t v = (int64_t)r;
    int k = 0;
    if (v == 0) return 0;
    while (++k < 8 && !(v >= -((int64_t)1 << (8 * k - 1)) && v < ((int64_t)1 << (8 * k - 1)))) {
    }
    return k;
}

/* Version 4's candidates: the polynomials of version 3 (order 0 to 2 in the integers of
 * the bits), the recurrence of a sampled sinusoid, x1 = a x0 - x_-1 with a =
 * (x0 + x_-2) / x_-1, in float64 (exact IEEE operations, no contraction: both ends get
 * the same bits), and the cubic in the integers. h: the newest first, n of them. 0 when
 * the candidate needs more or gives no number. */
enum { C_QUAD, C_LIN, C_CONST, C_SINE, C_CUBIC, N_CANDIDATES };

static int candidate(int c, const double *h, int n, uint64_t *out) {
    uint64_t h0 = bits_of(h[0]), h1 = bits_of(h[1]), h2 = bits_of(h[2]);
    double a, p;
    switch (c) {
    case C_QUAD: *out = 3u * h0 - 3u * h1 + h2; return 1;
    case C_LIN: *out = 2u * h0 - h1; return 1;
    case C_CONST: *out = h0; return 1;
    case C_CUBIC:
        if (n < 4) return 0;
        *out = 4u * h0 - 6u * h1 + 4u * h2 - bits_of(h[3]);
        return 1;
    default:
        if (h[1] == 0.0) return 0;
        a = (h[0] + h[2]) / h[1];
        p = a * h[0] - h[1];
        if (!finite_value(p)) return 0;
        *out = bits_of(p);
        return 1;
    }
}

/* Version 4: the candidate that would have predicted the base value best from the
 * exchanges before it (the fewest residual bytes; ties: the first in the order above). */
static int best_candidate(const HilBase *b, size_t i, int depth) {
    double past[HIL_HISTORY];
    for (int k = 0; k < depth; k++) past[k] = b->prev[k][i];
    uint64_t h0 = bits_of(b->values[i]), p;
    int best = C_QUAD, cost = 9;
    for (int c = 0; c < N_CANDIDATES; c++) {
        int k = candidate(c, past, depth, &p) ? residual_bytes(h0 - p) : 9;
        if (k < cost) cost = k, best = c;
    }
    return cost == 0 ? best : -1 - best; /* < 0: not exact, an equal value may do better */
}

static const uint64_t *relation(const HilBase *b, size_t i, uint64_t *out) {
    const HilRelations *r = b->relations;
    if (!r || !b->inputs) return NULL;
    for (size_t k = 0; k < r->n; k++) {
        if (r->at[k] != i) continue;
        double x = b->inputs[r->a[k]];
        if (r->b[k] != HIL_NO_INPUT) x = x - b->inputs[r->b[k]];
        *out = bits_of(x);
        return out;
    }
    return NULL;
}

/* Versions 3 and 4: the next value at place i as the base and its history predict it.
 * Version 3, in the integers of the 64 bits (wrapping): constant from one exchange,
 * linear from two, quadratic from three; exact integer arithmetic, so both ends agree.
 * Version 4: a relation the model defines (an output from this exchange's inputs); else,
 * with three exchanges of history, the best candidate on the last one, or, when that
 * missed, the value at an earlier place that was equal at the base (its value in this
 * frame, now: the frame's values before place i); else version 3's rule. */
static const uint64_t *predict(const HilBase *b, size_t i, int version, const double *now,
                               uint64_t *out) {
    if (version < 3 || !ref_of(b, i)) return NULL;
    uint64_t h0 = bits_of(b->values[i]);
    if (version >= 4 && relation(b, i, out)) return out;
    int depth = 0;
    while (depth < (int)HIL_HISTORY && b->prev[depth]) depth++;
    if (version >= 4 && i < HIL_PREDICT_MAX && depth >= 3) {
        int c = best_candidate(b, i, depth);
        if (c < 0) {
            for (size_t j = 0; j < i; j++)
                if (bits_of(b->values[j]) == h0 && same_bits(b->prev[0][j], b->prev[0][i])) {
                    *out = bits_of(now[j]);
                    return out;
                }
            c = -1 - c;
        }
        double h[HIL_HISTORY];
        h[0] = b->values[i];
        for (int k = 1; k < depth && k < (int)HIL_HISTORY; k++) h[k] = b->prev[k - 1][i];
        if (candidate(c, h, depth, out)) return out;
        *out = h0;
    } else if (i < HIL_PREDICT_MAX && b->prev[1]) {
        uint64_t h1 = bits_of(b->prev[0][i]), h2 = bits_of(b->prev[1][i]);
        *out = 3u * h0 - 3u * h1 + h2;
    } else if (i < HIL_PREDICT_MAX && b->prev[0]) {
        *out = 2u * h0 - bits_of(b->prev[0][i]);
    } else {
        *out = h0;
    }
    return out;
}

/* Layout: 0xC0 + type, flags, fields (status, which times follow, base, text),
 * seq u32, session u16, [keep_seq or ahead_status u8], [time f64] [h f64] [ahead_t f64],
 * n (u8; 255: u16 follows),
 * n 4-bit encodings (two a byte, the first in the low half), the values'
 * bytes, [text u16 + bytes], CRC-32, [MAC]. */
size_t hil_encode_v2(const HilFrame *f, const HilBase *base, const HilKey *key, uint8_t *out,
                     size_t cap) {
    int keyed = key && key->n > 0;
    const HilBase *b = f->base && base && base->values ? base : NULL;
    int v3 = f->version >= 3, v4 = f->version >= 4;
    /* version 3: a frame with as many values as its base does not say how many */
    int n_base = v3 && b && f->n_values > 0 && b->n == f->n_values;
    uint8_t fields = (uint8_t)(f->status & F_STATUS), flags = f->flags & (uint8_t)~HIL_FLAG_N_BASE;
    uint64_t pv[HIL_MAX_VALUES]; /* version 3: each value's prediction, made once */
    int has_h = f->type == HIL_STEP || (f->type == HIL_OUTPUTS && (f->flags & HIL_FLAG_AHEAD));
    int extra = (f->type != HIL_REPLY && (f->flags & HIL_FLAG_KEEP)) ||
                (f->type == HIL_REPLY && (f->flags & HIL_FLAG_AHEAD));
    /* version 3, LAST: a reply's base is its request's; a request's base and the step
     * ahead it keeps are those of the request before it: neither byte is sent */
    uint8_t before = (uint8_t)(f->seq - 1u);
    /* (version 4: the base's whole sequence number, since the frame then sends the low 8
     * bits of its own only; the receiver takes the rest from the base) */
    int last = v3 && (f->type == HIL_REPLY
                          ? b != NULL
                          : (b || (f->flags & HIL_FLAG_KEEP)) &&
                                (!b || (v4 ? b->seq + 1u == f->seq : (uint8_t)b->seq == before)) &&
                                (!(f->flags & HIL_FLAG_KEEP) || f->keep_seq == before));
    if (last && f->type != HIL_REPLY) extra = 0;
    /* version 4, LAST on a base, no MAC: the sequence number's low 8 bits only (the
     * receiver has the rest: the base's request, or the request it waits for) */
    int short_seq = v4 && last && b && !keyed;
    if (f->n_values > HIL_MAX_VALUES || f->text_len > HIL_MAX_TEXT) return 0;
    if (b) fields |= F_BASE;
    if (f->type != HIL_REPLY && !(b && same_bits(f->time, b->time))) fields |= F_TIME;
    if (has_h && !(b && same_bits(f->h, b->h))) fields |= F_H;
    if (f->type == HIL_OUTPUTS && (f->flags & HIL_FLAG_AHEAD) && !same_bits(f->ahead_t, f->time))
        fields |= F_TA;
    if (f->text_len) fields |= F_TEXT;
    const HilQuanta *qs = base ? base->quanta : NULL;
    uint8_t tags[HIL_MAX_VALUES];
    size_t size = V2_FIXED - (short_seq ? 3u : 0u) + (size_t)extra + (b != NULL && !last) + 8u * (((fields & F_TIME) != 0) + ((fields & F_H) != 0) +
                                                   ((fields & F_TA) != 0));
    if (n_base) flags |= HIL_FLAG_N_BASE;
    else size += f->n_values < 255 ? 1u : 3u;
    size += (f->n_values + 1u) / 2u;
    size_t qa = 0;
    for (uint16_t i = 0; i < f->n_values; i++) {
        tags[i] = (uint8_t)choose(f->values[i], ref_of(b, i), quantum_at(qs, i, &qa),
                                  predict(b, i, f->version, f->values, &pv[i]), v4);
        size += enc_size(tags[i], v4);
    }
    if (fields & F_TEXT) size += 2u + f->text_len;
    size += 4u;
    if (size + (keyed ? HIL_MAC_SIZE : 0u) > cap) return 0;
    uint8_t *p = out;
    *p++ = (uint8_t)((v4 ? HIL_V4_TAG : v3 ? HIL_V3_TAG : HIL_V2_TAG) | (last ? V3_LAST : 0u) |
                     f->type);
    *p++ = (uint8_t)(keyed ? flags | HIL_FLAG_MAC : flags & ~HIL_FLAG_MAC);
    *p++ = fields;
    if (short_seq) *p++ = (uint8_t)f->seq;
    else put_u32(p, f->seq), p += 4;
    put_u16(p, (uint16_t)f->session), p += 2;
    if (extra) *p++ = f->type == HIL_REPLY ? f->ahead_status : f->keep_seq;
    if (b && !last) *p++ = (uint8_t)b->seq;
    if (fields & F_TIME) put_u64(p, bits_of(f->time)), p += 8;
    if (fields & F_H) put_u64(p, bits_of(f->h)), p += 8;
    if (fields & F_TA) put_u64(p, bits_of(f->ahead_t)), p += 8;
    if (n_base) {
    } else if (f->n_values < 255) {
        *p++ = (uint8_t)f->n_values;
    } else {
        *p++ = 255, put_u16(p, f->n_values), p += 2;
    }
    memset(p, 0, (f->n_values + 1u) / 2u);
    for (uint16_t i = 0; i < f->n_values; i++) p[i / 2] |= (uint8_t)(tags[i] << (4 * (i % 2)));
    p += (f->n_values + 1u) / 2u;
    qa = 0;
    for (uint16_t i = 0; i < f->n_values; i++) {
        put_value(p, tags[i], f->values[i], ref_of(b, i), quantum_at(qs, i, &qa),
                  v3 && ref_of(b, i) ? &pv[i] : NULL, v4);
        p += enc_size(tags[i], v4);
    }
    if (fields & F_TEXT) {
        put_u16(p, f->text_len), p += 2;
        memcpy(p, f->text, f->text_len), p += f->text_len;
    }
    put_u32(p, short_seq ? hil_crc32_seq(f->seq, out, (size_t)(p - out)) : hil_crc32(out, (size_t)(p - out)));
    if (!keyed) return size;
    hil_mac(key, out, size, out + size);
    return size + HIL_MAC_SIZE;
}

/* Reads a field of k bytes at *p if it ends before end. */
#define NEED(k)                                                                                    \
    do {                                                                                           \
        if ((size_t)(end - p) < (size_t)(k)) return HIL_DECODE_LENGTH;                             \
    } while (0)

/* seq: a short frame's whole sequence number (its CRC checked with it), else unused */
static HilDecode parse_v2(const uint8_t *in, size_t n, const HilBase *base, uint32_t seq,
                          HilFrame *f) {
    const uint8_t *p = in + 3, *end = in + n - 4u;
    int v4 = (in[0] & 0xF0u) == HIL_V4_TAG, v3 = v4 || (in[0] & 0xF0u) == HIL_V3_TAG;
    int last = v3 && (in[0] & V3_LAST), version = v4 ? 4 : v3 ? 3 : 2;
    uint8_t type = in[0] & (v3 ? 0x07u : 0x0Fu), fields = in[2];
    uint64_t pv;
    if ((in[0] & 0xF0u) != HIL_V2_TAG && !v3) return HIL_DECODE_VERSION;
    if (type < HIL_HELLO || type > HIL_REPLY) return HIL_DECODE_TYPE;
    const HilBase *b = NULL;
    int has_h = type == HIL_STEP || (type == HIL_OUTPUTS && (in[1] & HIL_FLAG_AHEAD));
    int extra = (type != HIL_REPLY && (in[1] & HIL_FLAG_KEEP) && !last) ||
                (type == HIL_REPLY && (in[1] & HIL_FLAG_AHEAD));
    int short_seq = v4 && last && (fields & F_BASE) && !(in[1] & HIL_FLAG_MAC);
    f->type = type;
    f->flags = in[1];
    f->status = fields & F_STATUS;
    NEED(short_seq ? 3 : 6);
    if (short_seq) f->seq = seq, p++; /* its low 8 bits; the rest checked with the CRC */
    else f->seq = get_u32(p), p += 4;
    f->session = get_u16(p), p += 2;
    f->hash = 0;
    f->keep_seq = f->ahead_status = 0;
    if (last && type != HIL_REPLY && (in[1] & HIL_FLAG_KEEP)) f->keep_seq = (uint8_t)(f->seq - 1u);
    if (extra) {
        NEED(1);
        if (type == HIL_REPLY) f->ahead_status = *p++;
        else f->keep_seq = *p++;
    }
    f->base_id = 0;
    if (fields & F_BASE) { /* the base it names, of those this end holds */
        if (last && type == HIL_REPLY) { /* its request's: the one this end passes for it */
            const HilBase *a = base;
            while (a && a->answers != f->seq) a = a->older;
            a = a ? a : base;
            if (!a || !a->values) return HIL_DECODE_BASE;
            f->base_id = (uint8_t)a->seq;
        } else if (last) {
            f->base_id = (uint8_t)(f->seq - 1u);
        } else {
            NEED(1);
            f->base_id = *p++;
        }
        for (b = base; b && !(b->values && (uint8_t)b->seq == f->base_id); b = b->older) {
        }
        if (!b) return HIL_DECODE_BASE;
    }
    f->time = b ? b->time : 0.0;
    f->h = b && has_h ? b->h : 0.0;
    if (fields & F_TIME) {
        NEED(8);
        f->time = double_of(get_u64(p)), p += 8;
    }
    if (fields & F_H) {
        NEED(8);
        f->h = double_of(get_u64(p)), p += 8;
    }
    f->ahead_t = f->time;
    if (fields & F_TA) {
        NEED(8);
        f->ahead_t = double_of(get_u64(p)), p += 8;
    }
    size_t nv;
    if (v3 && (in[1] & HIL_FLAG_N_BASE)) { /* as many values as the base */
        if (!b) return HIL_DECODE_BASE;
        nv = b->n;
    } else {
        NEED(1);
        nv = *p++;
        if (nv == 255) {
            NEED(2);
            nv = get_u16(p), p += 2;
        }
    }
    if (nv > HIL_MAX_VALUES) return HIL_DECODE_LENGTH;
    NEED((nv + 1u) / 2u);
    const uint8_t *tags = p;
    p += (nv + 1u) / 2u;
    const HilQuanta *qs = base ? base->quanta : NULL;
    size_t qa = 0;
    for (size_t i = 0; i < nv; i++) {
        int tag = (tags[i / 2] >> (4 * (i % 2))) & 0x0F;
        const double *ref = ref_of(b, i);
        if ((tag == E_SAME || tag == E_QD8 || (tag >= E_XOR1 && tag <= E_XOR7) ||
             (v4 && tag == E_PRED)) &&
            !ref)
            return HIL_DECODE_BASE;
        NEED(enc_size(tag, v4));
        if (!get_value(p, tag, ref, quantum_at(qs, i, &qa), predict(b, i, version, f->values, &pv),
                       v4, &f->values[i]))
            return HIL_DECODE_QUANTUM;
        p += enc_size(tag, v4);
    }
    f->n_values = (uint16_t)nv;
    f->text_len = 0;
    if (fields & F_TEXT) {
        NEED(2);
        uint16_t tl = get_u16(p);
        p += 2;
        if (tl > HIL_MAX_TEXT) return HIL_DECODE_LENGTH;
        NEED(tl);
        memcpy(f->text, p, tl);
        f->text_len = tl;
        p += tl;
    }
    f->text[f->text_len] = '\0';
    if (p != end) return HIL_DECODE_LENGTH;
    f->version = (uint8_t)version;
    f->base = b != NULL;
    f->flags &= (uint8_t)~(v3 ? HIL_FLAG_N_BASE : 0u);
    return HIL_DECODE_OK;
}

/* Whether a frame is version 4's short form (LAST on a base, no MAC: 1 byte of sequence). */
static int short_frame(const uint8_t *in, size_t n) {
    return n >= 3 && (in[0] & 0xF0u) == HIL_V4_TAG && (in[0] & V3_LAST) && (in[2] & F_BASE) &&
           !(in[1] & HIL_FLAG_MAC);
}

/* A short frame's whole sequence number: of the numbers this end waits for (a request: the
 * one after a base's; a reply: the request it answers), the one with these low 8 bits whose
 * CRC matches. A reply may also answer an older request, the newest one sent with these
 * low bits: it is then stale, as a whole-numbered one would be. None: a damaged frame, or
 * an old one from further back. */
static int short_seq_of(const uint8_t *in, size_t n, const HilBase *base, uint32_t *seq) {
    int reply = (in[0] & 0x07u) == HIL_REPLY;
    uint32_t want = get_u32(in + n - 4u);
    for (const HilBase *b = base; b; b = b->older) {
        uint32_t c = reply ? b->answers : b->seq + 1u;
        if ((reply ? c != 0 : b->values != NULL) && (uint8_t)c == in[3] &&
            hil_crc32_seq(c, in, n - 4u) == want) {
            *seq = c;
            return 1;
        }
    }
    if (reply && base && base->answers) {
        uint32_t c = (base->answers & ~0xFFu) | in[3];
        if (c > base->answers) c -= 256u;
        if (hil_crc32_seq(c, in, n - 4u) == want) {
            *seq = c;
            return 1;
        }
    }
    return 0;
}

HilDecode hil_decode_v2(const uint8_t *in, size_t n, const HilKey *key, const HilBase *base,
                        HilFrame *f) {
    uint32_t seq = 0;
    if (short_frame(in, n)) { /* no MAC, and a CRC that needs the sequence number */
        if (key && key->n > 0) return HIL_DECODE_NO_MAC;
        if (n < V4_MIN) return HIL_DECODE_SHORT;
        if (!short_seq_of(in, n, base, &seq)) return HIL_DECODE_CRC;
        return parse_v2(in, n, base, seq, f);
    }
    HilDecode e = hil_frame_integrity(in, &n, key, 1, V2_MIN);
    return e != HIL_DECODE_OK ? e : parse_v2(in, n, base, 0, f);
}
