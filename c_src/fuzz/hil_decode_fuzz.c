/* hil_decode_fuzz.c - a libFuzzer target for the HIL decoders (protocol.c),
 * checked against wire_model.c, the protocol written again:
 *   - hil_decode accepts exactly the bytes wire_model accepts, with the same
 *     fields, and hil_encode of what it decoded gives the same bytes back;
 *     the same with a key (hil_decode_keyed: the MAC), every input both ways;
 *   - hil_cobs_decode fails exactly where wire_model's decoder fails, gives
 *     the same bytes otherwise, and COBS-encoding them decodes back.
 * Built with clang -fsanitize=fuzzer,address,undefined (c_src/fuzz/fuzz.mk).
 * With -DSTANDALONE (any C compiler) it has its own main: a deterministic
 * run over valid frames and their mutations, and --write-corpus DIR to seed
 * libFuzzer with valid frames. */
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

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    static uint8_t again[HIL_MAX_COBS * 2], out[HIL_MAX_COBS], ref[HIL_MAX_COBS];
    static const HilKey none = {{0}, 0};
    check_frame(data, size, &none);
    check_frame(data, size, &KEY);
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
        }
        return 0;
    }
    long valid = 0;
    for (long k = 0; k < runs; k++) {
        size_t n = valid_frame(buf);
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
    printf(
        "hil_decode_fuzz standalone: %ld inputs (%ld valid frames), decoders agree, 0 findings\n",
        runs, valid);
    return 0;
}
#endif
