/* iface.h - which variables of an FMU's table cross the HIL link, and the
 * interface hash both ends compare at the handshake. Built into the proxy FMU
 * (over the proxy's table) and into hil-target (over the controller's table):
 * the controller's own variables have value references below HIL_VR_BASE, so
 * both walk the same list. */
#ifndef HIL_IFACE_H
#define HIL_IFACE_H

#include "fmu_vartable.h"
#include "protocol.h"

#define HIL_IFACE_MAX 256u

#define HIL_VR_BASE 100000u /* the proxy's own variables: 100001.. */
#define HIL_VR_SAFE 200000u /* safe value of output vr X: parameter HIL_VR_SAFE + X */

/* A quantized input or output (model.toml `quantum`): at its place among the
 * inputs or outputs, quantum = num / params[param] (param HIL_NO_PARAM: num). */
#define HIL_NO_PARAM 0xFFFFu
typedef struct {
    uint16_t at, param;
    double num;
} HilQuantumRule;

typedef struct {
    const FmuVarInfo *params[HIL_IFACE_MAX];  /* numeric parameters, vr order */
    const FmuVarInfo *strings[HIL_IFACE_MAX]; /* String parameters, vr order */
    const FmuVarInfo *inputs[HIL_IFACE_MAX];
    const FmuVarInfo *outputs[HIL_IFACE_MAX];
    size_t n_params, n_strings, n_inputs, n_outputs;
    HilQuantumRule in_rules[HIL_QUANTA_MAX], out_rules[HIL_QUANTA_MAX];
    size_t n_in_rules, n_out_rules;
    HilRelations relations; /* at: the output's index among all outputs; a, b: inputs' */
    uint64_t hash;
} HilIface;

/* Fill from fmu_var_table; returns 0, or -1 (with why) when the interface
 * cannot cross the link (String inputs/outputs, too many values). */
int hil_iface_load(HilIface *iface, const char **why);

/* The quanta of the inputs and outputs for these parameter values (a CONFIG
 * frame's first n_params values): both ends compute them from the same frame.
 * Output places count among the outputs sent (their indices: sent, ascending).
 * A quantum that is not finite and > 0 is left out (its value goes whole). */
void hil_iface_quanta(const HilIface *iface, const double *params, const uint16_t *sent,
                      size_t n_sent, HilQuanta *in, HilQuanta *out);

/* The relations of the outputs sent (their indices: sent, ascending), at their places
 * among them: both ends take them from the same table (its rules are in the hash). */
void hil_iface_relations(const HilIface *iface, const uint16_t *sent, size_t n_sent,
                         HilRelations *out);

/* A variable's value as the float64 on the wire, and back (checked: integral
 * and in range for Integer/Enumeration, 0 or 1 for Boolean). */
double hil_get_number(const FmuVars *v, const FmuVarInfo *info);
int hil_set_number(FmuVars *v, const FmuVarInfo *info, double x);

#endif
