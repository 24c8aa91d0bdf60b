/* fmi_api.h - one FMU binary loaded with dlopen, FMI 2 or FMI 3, behind the
 * same small set of calls, so that the fuzz driver is written once. Every
 * call returns the FMI status (0 OK .. 4 Fatal). */
#ifndef FUZZ_FMI_API_H
#define FUZZ_FMI_API_H

#include <stddef.h>
#include <stdint.h>

typedef struct FmiApi FmiApi;

/* Loads dir/binaries/<platform>/<id>.so and instantiates it. NULL and a
 * message in why when that fails. */
FmiApi *fmi_open(const char *dir, const char *id, const char *token, int version, char *why,
                 size_t n);
void fmi_close(FmiApi *a);

long fmi_log_count(const FmiApi *a); /* messages logged so far */
const char *fmi_last_log(const FmiApi *a);

/* type: 'R' Real, 'I' Integer, 'E' Enumeration, 'B' Boolean, 'S' String */
int fmi_set_real(FmiApi *a, uint32_t vr, double x);
int fmi_set_int(FmiApi *a, char type, uint32_t vr, int64_t x);
int fmi_set_bool(FmiApi *a, uint32_t vr, int x);
int fmi_set_string(FmiApi *a, uint32_t vr, const char *s);
int fmi_get_reals(FmiApi *a, const uint32_t *vr, size_t n, double *out);
int fmi_get_ints(FmiApi *a, const uint32_t *vr, size_t n, int32_t *out); /* Integer */
int fmi_get_other(FmiApi *a, char type, uint32_t vr); /* Integer, Enumeration, Boolean, String */

int fmi_enter_init(FmiApi *a, double start);
int fmi_exit_init(FmiApi *a);
int fmi_do_step(FmiApi *a, double t, double h);
int fmi_terminate(FmiApi *a);
int fmi_reset(FmiApi *a);
int fmi_get_state(FmiApi *a, void **state);
int fmi_set_state(FmiApi *a, void *state);
int fmi_free_state(FmiApi *a, void **state);

#endif
