/* keyfile.c - the link's pre-shared key from a file (POSIX). The file holds
 * 32 to 64 hex digits; like ssh's private keys it must not be readable by
 * anyone but its owner. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "keyfile.h"

int hil_key_file(HilKey *key, const char *path, char *err, size_t n) {
    char text[512];
    const char *why;
    struct stat st;
    memset(key, 0, sizeof *key);
    int fd = open(path, O_RDONLY);
    if (fd < 0) {
        snprintf(err, n, "cannot read the key file '%.300s': %s", path, strerror(errno));
        return -1;
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, n, "the key file '%.300s' is not a regular file", path);
        close(fd);
        return -1;
    }
#ifndef _WIN32
    if (st.st_mode & (S_IRWXG | S_IRWXO)) {
        snprintf(err, n,
                 "the key file '%.300s' is open to others (mode %03o): `chmod 600 %.300s` so "
                 "that only its owner can read it",
                 path, (unsigned)(st.st_mode & 0777), path);
        close(fd);
        return -1;
    }
#endif
    ssize_t got = read(fd, text, sizeof text);
    close(fd);
    if (got < 0 || got == (ssize_t)sizeof text) {
        snprintf(err, n, "the key file '%.300s' %s", path,
                 got < 0 ? "cannot be read" : "is too long for a key (32 to 64 hex digits)");
        return -1;
    }
    if (hil_key_parse(key, text, (size_t)got, &why) != 0) {
        snprintf(err, n, "the key file '%.300s': %s (make one with `head -c 32 /dev/urandom | "
                         "od -An -tx1 | tr -d ' \\n' > FILE; chmod 600 FILE`)",
                 path, why);
        return -1;
    }
    return 0;
}
