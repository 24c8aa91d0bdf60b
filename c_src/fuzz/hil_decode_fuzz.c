/* hil_decode_fuzz.c - a libFuzzer target for the HIL decoders (protocol.c),
 * checked against wire_model.c, the protocol written again:
 *   - hil_decode accepts exactly the bytes wire_model accepts, with the same
 *     fields, and hil_encode of what it decoded gives the same bytes back;
 *     the same with a key (hil_decode_keyed: the MAC), every input both ways;
 *   - hil_cobs_decode fails exactly where wire_model's decoder fails, gives
 *     the same bytes otherwise, and COBS-encoding them decodes back;
 *   - version 2 (compact frames, relative to a base): any input hil_decode_v2
 *     takes, with either of the two bases a frame may name or none, encodes
 *     again and decodes back to the same fields and the same 64 bits of every
 *     value; the standalone run also sends frames of every encoding (equal to
 *     the base, integers, float32, XOR with the base, any bit pattern: -0.0,
 *     NaN payloads, subnormals) and checks that each value arrives bit for bit.
 * Built with clang -fsanitize=fuzzer,address,undefined (c_src/fuzz/fuzz.mk).
 * With -DSTANDALONE (any C compiler) it has its own main: a deterministic
 * run over valid frames and their mutations, and --write-corpus DIR to seed
 * libFuzzer with valid frames. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "protocol.h"
#include "wire_model.h"

static void broken(const char *what) {
    fprintf(stderr, "FINDING hil_decode_fuzz: %s\n", what);
    abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const HilKey KEY = {{0x5a, 0x01, 0x9c, 0x33, 0x70, 0xe4, 0x2b, 0x88, 0x10, 0xfe, 0x47,
                             0x61, 0xd2, 0x0b, 0xa9, 0x3c, 0x55, 0x8e, 0x07, 0xc1, 0x6d, 0xf0,
                             0x24, 0x9a, 0xb3, 0x48, 0x1f, 0xe6, 0x72, 0x0d, 0xc8, 0x39},
                            32};

static void use_key(const HilKey *key) { wm_set_key(key->bytes, key->n); }

static void check_frame(const uint8_t *data, size_t size, const HilKey *key) {
    static HilFrame f;
    static WmFrame w;
    static uint8_t again[HIL_MAX_COBS * 2];
    use_key(key);
    int ok = hil_decode_keyed(data, size, key, &f) == HIL_DECODE_OK;
    int ok_ref = wm_parse(data, size, &w);
    if (ok != ok_ref)
        broken(ok ? "protocol.c accepts a frame the protocol refuses"
                  : "protocol.c refuses a valid frame");
    if (ok) {
        if (f.type != w.type || f.status != w.status || f.flags != w.flags ||
            f.session != w.session || f.seq != w.seq || f.n_values != w.n_values ||
            f.text_len != w.text_len || f.hash != w.h_bits ||
            memcmp(f.values, w.values, 8u * w.n_values) != 0 ||
            memcmp(f.text, w.text, w.text_len) != 0 || f.text[f.text_len] != '\0')
            broken("protocol.c decodes other fields than the protocol says");
        size_t n = hil_encode_keyed(&f, key, again, sizeof again);
        if (n != size || memcmp(again, data, size) != 0)
            broken("encoding a decoded frame does not give its bytes back");
    }
}

/* ---- version 2 ---------------------------------------------------------- */

static double base_new[HIL_MAX_VALUES], base_old[HIL_MAX_VALUES], base_oldest[HIL_MAX_VALUES],
    base_3[HIL_MAX_VALUES], base_4[HIL_MAX_VALUES], request_in[HIL_MAX_VALUES];
/* version 4: outputs defined from the request's inputs (one an input, one a difference) */
static HilRelations relations = {2, {1, 3}, {0, 2}, {HIL_NO_INPUT, 1}};
/* quantized values at some places: encoder counts, a tiny and a huge quantum */
static HilQuanta quanta;
/* versions 3 and 4's history: the newer base has four exchanges before it (version 3
 * uses two), the older one three; both carry version 4's relations */
static HilBase older = {base_old, HIL_MAX_VALUES, 1.0, 0.012, 0x2311u, NULL, &quanta,
                        {base_oldest, base_3, base_4, NULL}, 0, &relations, request_in};
static HilBase newer = {base_new, HIL_MAX_VALUES, 1.012, 0.012, 0x2312u, &older, &quanta,
                        {base_old, base_oldest, base_3, base_4}, 0, &relations, request_in};
static HilBase unbased = {NULL, 0, 0.0, 0.0, 0u, NULL, &quanta, {NULL, NULL, NULL, NULL}, 0, NULL,
                          NULL}; /* whole values */

static double quantum_at(unsigned i) {
    for (size_t j = 0; j < quanta.n; j++)
        if (quanta.at[j] == i) return quanta.q[j];
    return 0.0;
}

static uint64_t bits(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

static void make_bases(void) {
    static int made;
    if (made) return;
    static const double q[] = {2.0 * 3.14159265358979323846 / 1024.0, 2.0 * 3.14159265358979323846 / 4096.0,
                               1e-3, 1e-300, 1e300};
    for (unsigned i = 1; i < 64 && quanta.n < HIL_QUANTA_MAX; i += 4) {
        quanta.at[quanta.n] = (uint16_t)i;
        quanta.q[quanta.n] = q[quanta.n % 5];
        quanta.n++;
    }
    for (unsigned i = 0; i < HIL_MAX_VALUES; i++) { /* moving values, whole numbers, zeros */
        base_old[i] = i % 3 == 0 ? (double)i - 100.0 : 0.1 * i + 1e-3 * (i % 7);
        base_oldest[i] = i % 2 ? base_old[i] - 2e-9 * (i + 1) : -base_old[i];
        base_new[i] = i % 5 == 0 ? base_old[i] : base_old[i] + 1e-9 * (i + 1);
        double qi = quantum_at(i);
        if (qi > 0.0 && qi < 1.0) { /* counts, as an encoder gives them */
            base_old[i] = qi * (double)(int32_t)(i * 37u) - qi * 300.0;
            base_new[i] = i % 8 == 1 ? base_old[i] : base_old[i] + qi * (double)(i % 5);
        }
        /* version 4: two more exchanges before, on a sinusoid at some places, and the
         * request's inputs the relations read */
        base_3[i] = i % 4 == 0 ? 0.5 * sin(0.3 * i) : base_oldest[i] - 1e-9 * (i % 3);
        base_4[i] = i % 4 == 0 ? 0.5 * sin(0.3 * i - 0.3) : base_3[i] + (double)(i % 2);
        request_in[i] = i % 6 == 0 ? base_new[i] : 0.25 * (double)i - 3.0;
    }
    made = 1;
}

/* Fields both frames must agree on (a, sent or first decoded; b, decoded). */
static int same_v2(const HilFrame *a, const HilFrame *b) {
    int has_h = a->type == HIL_STEP || (a->type == HIL_OUTPUTS && (a->flags & HIL_FLAG_AHEAD));
    int ahead = a->type == HIL_OUTPUTS && (a->flags & HIL_FLAG_AHEAD);
    if (a->type != b->type || (a->status & 7u) != b->status ||
        ((a->flags ^ b->flags) & ~HIL_FLAG_MAC) || a->seq != b->seq ||
        (a->session & 0xFFFFu) != b->session || a->n_values != b->n_values ||
        a->text_len != b->text_len || memcmp(a->text, b->text, a->text_len) != 0)
        return 0;
    if (a->type != HIL_REPLY && bits(a->time) != bits(b->time)) return 0;
    if (has_h && bits(a->h) != bits(b->h)) return 0;
    if (ahead && bits(a->ahead_t) != bits(b->ahead_t)) return 0;
    if (a->type == HIL_REPLY && (a->flags & HIL_FLAG_AHEAD) && a->ahead_status != b->ahead_status)
        return 0;
    if (a->type != HIL_REPLY && (a->flags & HIL_FLAG_KEEP) && a->keep_seq != b->keep_seq) return 0;
    for (unsigned i = 0; i < a->n_values; i++)
        if (bits(a->values[i]) != bits(b->values[i])) return 0;
    return 1;
}

static void check_v2(const uint8_t *data, size_t size, const HilKey *key) {
    static HilFrame f, g;
    static uint8_t again[HIL_MAX_FRAME + HIL_MAC_SIZE];
    make_bases();
    if (hil_decode_v2(data, size, key, &newer, &f) != HIL_DECODE_OK) return;
    /* a version 3 reply refers to the base passed first: here the newer one */
    const HilBase *named = !f.base ? &unbased : f.base_id == (uint8_t)newer.seq ? &newer : &older;
    size_t n = hil_encode_v2(&f, named, key, again, sizeof again);
    if (n == 0) broken("version 2: a frame it decoded does not encode again");
    if (hil_decode_v2(again, n, key, &newer, &g) != HIL_DECODE_OK)
        broken("version 2: a frame encoded from a decoded one does not decode");
    if (!same_v2(&f, &g) || g.base != f.base || g.base_id != f.base_id)
        broken("version 2: decoding, encoding and decoding again changes the frame");
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    static uint8_t again[HIL_MAX_COBS * 2], out[HIL_MAX_COBS], ref[HIL_MAX_COBS];
    static const HilKey none = {{0}, 0};
    check_frame(data, size, &none);
    check_frame(data, size, &KEY);
    check_v2(data, size, &none);
    check_v2(data, size, &KEY);
    size_t n = hil_cobs_decode(data, size, out, sizeof out);
    size_t m = wm_cobs_decode(data, size, ref, sizeof ref);
    /* protocol.c returns 0 for a malformed input (and for an empty one) */
    int bad = n == 0 && size > 0, bad_ref = m == (size_t)-1;
    if (size > 0 && !bad_ref && m == 0 && n == 0) bad = 0; /* decodes to nothing: both fine */
    if (bad != bad_ref) broken("the two COBS decoders disagree on whether the input is valid");
    if (!bad && size > 0) {
        if (n != m || memcmp(out, ref, n) != 0) broken("the two COBS decoders give other bytes");
        size_t e = hil_cobs_encode(out, n, again, sizeof again);
        size_t back = hil_cobs_decode(again, e, ref, sizeof ref);
        if (e == 0 || memchr(again, 0, e) || back != n || memcmp(ref, out, n) != 0)
            broken("COBS encoding of decoded bytes does not decode back");
    }
    return 0;
}

#ifdef STANDALONE
static uint64_t rng = 88172645463325252ull;
static uint64_t next(void) {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
}

static size_t valid_frame(uint8_t *buf) {
    static WmFrame w;
    memset(&w, 0, sizeof w);
    w.type = 1 + (unsigned)(next() % 7);
    w.status = (unsigned)(next() % 5);
    w.flags = (unsigned)(next() % 8);
    w.session = (uint32_t)next();
    w.seq = (uint32_t)next();
    w.time_bits = next();
    w.h_bits = next();
    w.n_values = (unsigned)(next() % 6 == 0 ? next() % 257 : next() % 8);
    for (unsigned i = 0; i < w.n_values; i++) w.values[i] = (double)(int64_t)next() / 1e3;
    w.text_len = (unsigned)(next() % 5 == 0 ? next() % 1025 : next() % 40);
    for (unsigned i = 0; i < w.text_len; i++) w.text[i] = (uint8_t)next();
    static const HilKey none = {{0}, 0};
    use_key(next() % 2 ? &KEY : &none); /* half of them keyed */
    return wm_build(&w, buf);
}

/* A value of each of version 2's encodings (ref: the base's value here, or NULL;
 * q: the quantum here, or 0). */
static double v2_value(const double *ref, double q) {
    uint64_t u = next();
    double x;
    if (q > 0.0 && next() % 2) { /* a count: small, large, or the base's and a step */
        int32_t k = next() % 3 == 0 ? (int32_t)u : next() % 2 ? (int32_t)(int16_t)u : (int32_t)(u % 16777216u) - 8388608;
        if (ref && next() % 2) {
            double y = floor(*ref / q + 0.5);
            if (y > -2e9 && y < 2e9) k = (int32_t)y + (int32_t)(int8_t)u;
        }
        return (double)k * q;
    }
    switch (next() % 8) {
    case 0: return ref ? *ref : 0.25;
    case 1: return (double)(int8_t)u;
    case 2: return (double)(int32_t)u;
    case 3: return (double)(float)((double)(int64_t)u * 1e-12);
    case 4:
        if (ref) { /* the base's value with its low 1 to 7 bytes changed */
            int k = 1 + (int)(next() % 7);
            u = bits(*ref) ^ (u & ((1ull << (8 * k)) - 1u));
        }
        break;
    case 5: return next() % 2 ? -0.0 : 0.0;
    case 6: u = (u & 0x800FFFFFFFFFFFFFull) | (next() % 2 ? 0x7FF0000000000000ull : 0); break;
    default: break; /* any 64 bits */
    }
    memcpy(&x, &u, sizeof x);
    return x;
}

/* A valid version 2 frame in buf (its size); *sent: what it says. */
static size_t valid_v2(uint8_t *buf, HilFrame *sent) {
    static const HilKey none = {{0}, 0};
    static const uint8_t flags[] = {0, HIL_FLAG_HAS_OUTPUTS, HIL_FLAG_KEEP, HIL_FLAG_AHEAD,
                                    HIL_FLAG_AHEAD | HIL_FLAG_KEEP, HIL_FLAG_WATCHDOG};
    make_bases();
    memset(sent, 0, sizeof *sent);
    sent->version = (uint8_t)(2 + next() % 3);
    sent->type = (uint8_t)(HIL_HELLO + next() % (HIL_REPLY - HIL_HELLO + 1));
    sent->status = (uint8_t)(next() % 5);
    sent->flags = flags[next() % sizeof flags];
    sent->session = (uint32_t)next();
    sent->seq = (uint32_t)next();
    sent->time = next() % 2 ? newer.time : (double)(next() % 100000) * 0.012;
    sent->h = next() % 2 ? newer.h : 0.024;
    sent->ahead_t = next() % 2 ? sent->time : sent->time + 0.012;
    sent->keep_seq = (uint8_t)next();
    sent->ahead_status = (uint8_t)(next() % 5);
    sent->n_values = (uint16_t)(next() % 6 == 0 ? next() % (HIL_MAX_VALUES + 1) : next() % 12);
    const HilBase *base = next() % 4 ? (next() % 3 ? &newer : &older) : NULL;
    sent->base = base != NULL;
    if (base && next() % 2) sent->seq = base->seq + 1u; /* the request after its base: LAST */
    for (unsigned i = 0; i < sent->n_values; i++)
        sent->values[i] = v2_value(base ? &base->values[i] : NULL, quantum_at(i));
    if (!base) base = &unbased;
    sent->text_len = (uint16_t)(next() % 5 == 0 ? next() % 60 : 0);
    for (unsigned i = 0; i < sent->text_len; i++) sent->text[i] = (char)next();
    const HilKey *key = next() % 2 ? &KEY : &none;
    size_t n = hil_encode_v2(sent, base, key, buf, HIL_MAX_FRAME + HIL_MAC_SIZE);
    static HilFrame got;
    /* a version 3 reply refers to its request's base: the one the receiver passes first,
     * as the base of the request it waits for (version 4 sends that one's low 8 bits) */
    static HilBase waiting;
    waiting = *base, waiting.answers = sent->seq;
    const HilBase *chain = sent->version >= 3 && sent->type == HIL_REPLY && sent->base ? &waiting : &newer;
    if (n == 0 || hil_decode_v2(buf, n, key, chain, &got) != HIL_DECODE_OK)
        broken("version 2: a frame it encoded does not decode");
    if (!same_v2(sent, &got))
        broken("version 2: a value, a time or a field does not arrive bit for bit");
    use_key(key);
    return n;
}

int main(int argc, char **argv) {
    static uint8_t buf[HIL_MAX_COBS * 2], enc[HIL_MAX_COBS * 2];
    long runs = argc > 2 && !strcmp(argv[1], "--runs") ? atol(argv[2]) : 100000;
    if (argc > 2 && !strcmp(argv[1], "--write-corpus")) {
        for (int i = 0; i < 64; i++) {
            char path[4200];
            size_t n = valid_frame(buf);
            snprintf(path, sizeof path, "%s/frame-%02d", argv[2], i);
            FILE *f = fopen(path, "wb");
            if (!f || fwrite(buf, 1, n, f) != n) return 2;
            fclose(f);
            size_t m = wm_cobs_encode(buf, n, enc);
            snprintf(path, sizeof path, "%s/cobs-%02d", argv[2], i);
            f = fopen(path, "wb");
            if (!f || fwrite(enc, 1, m, f) != m) return 2;
            fclose(f);
            static HilFrame sent;
            n = valid_v2(buf, &sent);
            snprintf(path, sizeof path, "%s/v2-%02d", argv[2], i);
            f = fopen(path, "wb");
            if (!f || fwrite(buf, 1, n, f) != n) return 2;
            fclose(f);
        }
        return 0;
    }
    long valid = 0, v2 = 0;
    for (long k = 0; k < runs; k++) {
        static HilFrame sent;
        int compact = k % 3 == 2;
        size_t n = compact ? valid_v2(buf, &sent) : valid_frame(buf);
        v2 += compact;
        if (k % 2 && n > 0) {
            switch (next() % 5) {
            case 0: buf[next() % n] ^= (uint8_t)(1u << (next() % 8)); break;
            case 1: n = (size_t)(next() % n); break;
            case 2:
                buf[6 + next() % 2] ^= (uint8_t)next();
                wm_fix_crc(buf, n);
                break;
            case 3:
                for (size_t i = 0; i < n; i++) buf[i] = (uint8_t)next();
                break;
            default:
                n = wm_cobs_encode(buf, n, enc), memcpy(buf, enc, n),
                buf[next() % n] = (uint8_t)next();
            }
        }
        valid += wm_parse(buf, n, &(WmFrame){0}); /* with the key it was built with */
        LLVMFuzzerTestOneInput(buf, n);
    }
    printf("hil_decode_fuzz standalone: %ld inputs (%ld valid version 1 frames, %ld version 2 "
           "frames and their mutations), decoders agree, 0 findings\n",
           runs, valid, v2);
    return 0;
}
#endif
