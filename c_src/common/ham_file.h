/* ham_file.h - a Hammerstein parameter-set file: the five models of eq. (10)
 * (m_a = p = 3, degrees and volts at 12 ms), one row per voltage difference:
 *
 *   # comment
 *   dV a1 a2 a3 r1 r2 r3        (dV = 1, 2, 3, 4, 5, each exactly once, any order)
 *
 * as `cosim identify` writes it (hammerstein_models.txt). Plain C, no FMI. */
#ifndef HAM_FILE_H
#define HAM_FILE_H

#include <stddef.h>

#include "hammerstein.h"

/* Fills t from the file. Returns 0, or -1 with a message in err (naming the
 * line and what is wrong). */
int ham_file_read(const char *path, HamTable *t, char *err, size_t errlen);

#endif
