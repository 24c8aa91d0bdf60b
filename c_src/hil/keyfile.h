/* keyfile.h - read the HIL link's pre-shared key from a file (keyfile.c). */
#ifndef HIL_KEYFILE_H
#define HIL_KEYFILE_H

#include <stddef.h>

#include "mac.h"

/* 0, or -1 with err naming the file and what to do. */
int hil_key_file(HilKey *key, const char *path, char *err, size_t n);

#endif
