/* mac.c - keyed BLAKE2s over a frame, and the key's text form (mac.h). */
#include <string.h>

#include "blake2/blake2.h"
#include "mac.h"

void hil_mac(const HilKey *key, const uint8_t *data, size_t n, uint8_t tag[HIL_MAC_SIZE]) {
    blake2s(tag, HIL_MAC_SIZE, data, n, key->bytes, key->n);
}

int hil_mac_ok(const HilKey *key, const uint8_t *data, size_t n, const uint8_t *tag) {
    uint8_t want[HIL_MAC_SIZE];
    uint8_t diff = 0;
    hil_mac(key, data, n, want);
    for (size_t i = 0; i < HIL_MAC_SIZE; i++) diff |= (uint8_t)(want[i] ^ tag[i]);
    return diff == 0;
}

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

int hil_key_parse(HilKey *key, const char *text, size_t n, const char **why) {
    size_t digits = 0;
    memset(key, 0, sizeof *key);
    for (size_t i = 0; i < n; i++) {
        char c = text[i];
        if (c == ' ' || c == '\t' || c == '\r' || c == '\n') continue;
        int d = hex_digit(c);
        if (d < 0) {
            *why = "the key holds a character that is no hex digit";
            return -1;
        }
        if (digits >= 2u * HIL_KEY_MAX) {
            *why = "the key is longer than 64 hex digits (32 bytes)";
            return -1;
        }
        key->bytes[digits / 2] = (uint8_t)(key->bytes[digits / 2] << 4 | d);
        digits++;
    }
    if (digits % 2 || digits < 2u * HIL_KEY_MIN) {
        memset(key, 0, sizeof *key);
        *why = "the key must be 32 to 64 hex digits (16 to 32 bytes), an even number";
        return -1;
    }
    key->n = digits / 2;
    return 0;
}
