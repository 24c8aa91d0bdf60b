/* mac.h - the MAC of the HIL link: keyed BLAKE2s (RFC 7693, the reference code
 * in blake2/), 16 bytes, over every byte of a frame before it. No I/O: the
 * proxy FMU, hil-target and the firmware share it. Reading a key file is in
 * keyfile.c (POSIX only; the firmware has its key built in). */
#ifndef HIL_MAC_H
#define HIL_MAC_H

#include <stddef.h>
#include <stdint.h>

#define HIL_KEY_MIN 16u /* bytes */
#define HIL_KEY_MAX 32u /* BLAKE2s's longest key */
#define HIL_MAC_SIZE 16u

typedef struct {
    uint8_t bytes[HIL_KEY_MAX];
    size_t n; /* 0: no key, frames carry no MAC */
} HilKey;

void hil_mac(const HilKey *key, const uint8_t *data, size_t n, uint8_t tag[HIL_MAC_SIZE]);
/* 1 when the tag over data is right; compares in constant time. */
int hil_mac_ok(const HilKey *key, const uint8_t *data, size_t n, const uint8_t *tag);

/* The key from its text: 32 to 64 hex digits (16 to 32 bytes), blanks and
 * newlines ignored. Returns 0, or -1 with why. */
int hil_key_parse(HilKey *key, const char *text, size_t n, const char **why);

#endif
