/* iface.c - the variables that cross the HIL link and their hash. */
#include <math.h>
#include <string.h>

#include "iface.h"
#include "protocol.h"

static uint64_t hash_var(uint64_t h, const FmuVarInfo *v) {
    uint8_t tag[6] = {(uint8_t)v->vr,         (uint8_t)(v->vr >> 8), (uint8_t)(v->vr >> 16),
                      (uint8_t)(v->vr >> 24), (uint8_t)v->type,      (uint8_t)v->causality};
    h = hil_hash_bytes(h, tag, sizeof tag);
    return hil_hash_bytes(h, v->name, strlen(v->name) + 1); /* with its NUL: names stay apart */
}

static const FmuVarQuantum *quantum_of(uint32_t vr) {
    for (size_t i = 0; i < fmu_var_quantum_count; i++)
        if (fmu_var_quanta[i].vr == vr) return &fmu_var_quanta[i];
    return NULL;
}

/* A quantized input or output: its rule hashed too, so two ends that would read
 * a count of quanta differently are refused at HELLO. */
static uint64_t hash_quantum(uint64_t h, const FmuVarQuantum *q) {
    uint8_t tag[13] = {'Q'};
    uint64_t u;
    memcpy(&u, &q->num, sizeof u);
    for (int i = 0; i < 8; i++) tag[1 + i] = (uint8_t)(u >> (8 * i));
    for (int i = 0; i < 4; i++) tag[9 + i] = (uint8_t)(q->per_vr >> (8 * i));
    return hil_hash_bytes(h, tag, sizeof tag);
}

/* An output defined from inputs: its rule hashed too, so that two ends predict alike. */
static uint64_t hash_relation(uint64_t h, const FmuVarRelation *r) {
    uint8_t tag[9] = {'R'};
    for (int i = 0; i < 4; i++) tag[1 + i] = (uint8_t)(r->a_vr >> (8 * i));
    for (int i = 0; i < 4; i++) tag[5 + i] = (uint8_t)(r->b_vr >> (8 * i));
    return hil_hash_bytes(h, tag, sizeof tag);
}

static size_t input_index(const HilIface *f, uint32_t vr) {
    for (size_t i = 0; i < f->n_inputs; i++)
        if (f->inputs[i]->vr == vr) return i;
    return HIL_NO_INPUT;
}

static int add_relations(HilIface *f, const char **why) {
    for (size_t i = 0; i < f->n_outputs; i++)
        for (size_t k = 0; k < fmu_var_relation_count; k++) {
            const FmuVarRelation *r = &fmu_var_relations[k];
            if (r->vr != f->outputs[i]->vr) continue;
            HilRelations *rel = &f->relations;
            size_t a = input_index(f, r->a_vr), b = r->b_vr ? input_index(f, r->b_vr) : HIL_NO_INPUT;
            if (rel->n >= HIL_RELATIONS_MAX || a == HIL_NO_INPUT || (r->b_vr && b == HIL_NO_INPUT)) {
                *why = "a wire_relation names an input that does not cross the link, or more than 16";
                return -1;
            }
            rel->at[rel->n] = (uint16_t)i, rel->a[rel->n] = (uint16_t)a, rel->b[rel->n++] = (uint16_t)b;
        }
    return 0;
}

static const FmuVarRelation *relation_of(uint32_t vr) {
    for (size_t i = 0; i < fmu_var_relation_count; i++)
        if (fmu_var_relations[i].vr == vr) return &fmu_var_relations[i];
    return NULL;
}

static int add_rule(HilIface *f, const FmuVarInfo *v, size_t at, const char **why) {
    const FmuVarQuantum *q = quantum_of(v->vr);
    if (!q) return 0;
    HilQuantumRule *rules = v->causality == FMU_INPUT ? f->in_rules : f->out_rules;
    size_t *n = v->causality == FMU_INPUT ? &f->n_in_rules : &f->n_out_rules;
    if (*n >= HIL_QUANTA_MAX) {
        *why = "more than 16 quantized inputs or outputs";
        return -1;
    }
    rules[*n].at = (uint16_t)at;
    rules[*n].num = q->num;
    rules[*n].param = HIL_NO_PARAM;
    for (size_t i = 0; q->per_vr && i < f->n_params; i++)
        if (f->params[i]->vr == q->per_vr) rules[*n].param = (uint16_t)i;
    if (q->per_vr && rules[*n].param == HIL_NO_PARAM) {
        *why = "a quantum names a parameter that does not cross the link";
        return -1;
    }
    (*n)++;
    return 0;
}

int hil_iface_load(HilIface *f, const char **why) {
    memset(f, 0, sizeof *f);
    uint64_t h = HIL_HASH_INIT;
    uint8_t version = HIL_VERSION;
    h = hil_hash_bytes(h, &version, 1);
    for (size_t i = 0; i < fmu_var_count; i++) {
        const FmuVarInfo *v = &fmu_var_table[i];
        if (v->vr >= HIL_VR_BASE || v->variability == FMU_CONSTANT) continue;
        size_t *n;
        const FmuVarInfo **list;
        if (v->causality == FMU_PARAMETER && v->type == FMU_STRING)
            n = &f->n_strings, list = f->strings;
        else if (v->causality == FMU_PARAMETER) n = &f->n_params, list = f->params;
        else if (v->causality == FMU_INPUT) n = &f->n_inputs, list = f->inputs;
        else if (v->causality == FMU_OUTPUT) n = &f->n_outputs, list = f->outputs;
        else continue;
        if (v->type == FMU_STRING && v->causality != FMU_PARAMETER) {
            *why = "String inputs and outputs cannot cross the HIL link (values are float64)";
            return -1;
        }
        if (*n >= HIL_IFACE_MAX) {
            *why = "more than 256 variables of one kind";
            return -1;
        }
        list[(*n)++] = v;
        h = hash_var(h, v);
        const FmuVarQuantum *q = quantum_of(v->vr);
        if (q && (v->causality == FMU_INPUT || v->causality == FMU_OUTPUT)) h = hash_quantum(h, q);
        const FmuVarRelation *r = relation_of(v->vr);
        if (r && v->causality == FMU_OUTPUT) h = hash_relation(h, r);
    }
    if (add_relations(f, why) != 0) return -1;
    for (size_t i = 0; i < f->n_inputs; i++)
        if (add_rule(f, f->inputs[i], i, why) != 0) return -1;
    for (size_t i = 0; i < f->n_outputs; i++)
        if (add_rule(f, f->outputs[i], i, why) != 0) return -1;
    if (f->n_params + f->n_outputs > HIL_MAX_VALUES) {
        *why = "parameters and safe outputs do not fit one CONFIG frame (256 values)";
        return -1;
    }
    f->hash = h;
    return 0;
}

/* sent == NULL: every value is sent, a place is its index */
static void quanta_of(const HilQuantumRule *rules, size_t n, const double *params,
                      const uint16_t *sent, size_t n_sent, HilQuanta *out) {
    out->n = 0;
    size_t j = 0;
    for (size_t i = 0; i < n; i++) {
        double q = rules[i].param == HIL_NO_PARAM ? rules[i].num : rules[i].num / params[rules[i].param];
        if (!(q > 0.0 && q < INFINITY)) continue;
        if (sent) {
            while (j < n_sent && sent[j] < rules[i].at) j++;
            if (j == n_sent || sent[j] != rules[i].at) continue; /* not sent */
        }
        out->at[out->n] = (uint16_t)(sent ? j : rules[i].at);
        out->q[out->n++] = q;
    }
}

void hil_iface_quanta(const HilIface *f, const double *params, const uint16_t *sent,
                      size_t n_sent, HilQuanta *in, HilQuanta *out) {
    quanta_of(f->in_rules, f->n_in_rules, params, NULL, 0, in);
    quanta_of(f->out_rules, f->n_out_rules, params, sent, n_sent, out);
}

void hil_iface_relations(const HilIface *f, const uint16_t *sent, size_t n_sent,
                         HilRelations *out) {
    out->n = 0;
    for (size_t k = 0; k < f->relations.n; k++)
        for (size_t j = 0; j < n_sent; j++)
            if (sent[j] == f->relations.at[k]) {
                out->at[out->n] = (uint16_t)j;
                out->a[out->n] = f->relations.a[k], out->b[out->n++] = f->relations.b[k];
            }
}

double hil_get_number(const FmuVars *vars, const FmuVarInfo *info) {
    const char *p = (const char *)vars + info->offset;
    double d;
    int32_t k;
    bool b;
    switch (info->type) {
    case FMU_REAL: memcpy(&d, p, sizeof d); return d;
    case FMU_INTEGER:
    case FMU_ENUMERATION: memcpy(&k, p, sizeof k); return (double)k;
    case FMU_BOOLEAN: memcpy(&b, p, sizeof b); return b ? 1.0 : 0.0;
    case FMU_STRING: break;
    }
    return 0.0;
}

int hil_set_number(FmuVars *vars, const FmuVarInfo *info, double x) {
    char *p = (char *)vars + info->offset;
    if (info->type == FMU_REAL) {
        memcpy(p, &x, sizeof x);
        return 0;
    }
    if (info->type == FMU_BOOLEAN) {
        if (x != 0.0 && x != 1.0) return -1;
        bool b = x == 1.0;
        memcpy(p, &b, sizeof b);
        return 0;
    }
    if (info->type == FMU_STRING || !(x >= -2147483648.0 && x <= 2147483647.0) || x != floor(x))
        return -1;
    int32_t k = (int32_t)x;
    memcpy(p, &k, sizeof k);
    return 0;
}
