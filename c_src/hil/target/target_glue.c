/* target_glue.c - runs the controller's model code (its model.c and core,
 * compiled from the same files as its FMU) behind the HIL protocol: the same
 * hook calls, in the same order, as the FMI glue makes for the same FMI calls
 * (see PROTOCOL.md, "What the target does"). */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "target_glue.h"

void fmu_log(FmuInstance *fi, FmuStatus status, const char *category, const char *fmt, ...) {
    char msg[HIL_MAX_TEXT + 1];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (status >= FMU_WARNING) snprintf(fi->last_message, sizeof fi->last_message, "%s", msg);
    if (status >= FMU_WARNING || fi->verbose)
        fprintf(stderr, "hil-target: %s: %s\n", category, msg);
}

const char *fmu_resource_dir(const FmuInstance *fi) { return fi->resources; }

int target_load(Target *t, const char *resources, int verbose, const char **why) {
    memset(t, 0, sizeof *t);
    snprintf(t->fi.resources, sizeof t->fi.resources, "%s", resources ? resources : "");
    t->fi.verbose = verbose;
    if (hil_iface_load(&t->iface, why) != 0) return -1;
    target_restart(t);
    return 0;
}

void target_restart(Target *t) {
    memset(&t->m, 0, sizeof t->m);
    fmu_vars_start(&t->m.v);
    model_reset(&t->m);
    memset(t->safe, 0, sizeof t->safe);
    t->q_in.n = t->q_out.n = 0;
    t->rel.n = 0;
    t->n_sent = t->iface.n_outputs;
    for (size_t i = 0; i < t->n_sent; i++) t->sent[i] = (uint16_t)i;
    t->time = 0.0;
    t->initialized = 0;
    t->base[0].valid = t->base[1].valid = 0;
    t->ahead = 0;
}

static void reply_status(Target *t, HilFrame *rep, FmuStatus s, const char *fallback) {
    rep->status = (uint8_t)s;
    const char *text = s == FMU_OK ? "" : t->fi.last_message[0] ? t->fi.last_message : fallback;
    size_t n = strlen(text);
    if (n > HIL_MAX_TEXT) n = HIL_MAX_TEXT;
    memcpy(rep->text, text, n);
    rep->text[n] = '\0';
    rep->text_len = (uint16_t)n;
}

static FmuStatus refuse(Target *t, const char *fmt, const char *name, double x) {
    fmu_log(&t->fi, FMU_ERROR, "logStatusError", fmt, name, x);
    return FMU_ERROR;
}

/* The checks fmu_access.c makes when a value is set (fmu_vartable.c). */
static FmuStatus set_value(Target *t, const FmuVarInfo *v, double x) {
    if (fmu_var_check_number(&t->fi, "HIL input", v, x) != FMU_OK) return FMU_ERROR;
    if (hil_set_number(&t->m.v, v, x) != 0)
        return refuse(t, "'%s' = %.17g is not a value of its type", v->name, x);
    return FMU_OK;
}

static FmuStatus set_inputs(Target *t, const HilFrame *req) {
    if (req->n_values != t->iface.n_inputs) {
        fmu_log(&t->fi, FMU_ERROR, "logStatusError",
                "frame has %u input values, the controller "
                "has %zu inputs",
                (unsigned)req->n_values, t->iface.n_inputs);
        return FMU_ERROR;
    }
    for (size_t i = 0; i < t->iface.n_inputs; i++) {
        FmuStatus s = set_value(t, t->iface.inputs[i], req->values[i]);
        if (s != FMU_OK) return s;
    }
    return FMU_OK;
}

/* model_outputs plus the finiteness check of fmu_access.c (fmu_vartable.c), into the
 * reply. */
static FmuStatus outputs_into(Target *t, double time, HilFrame *rep) {
    FmuStatus s = model_outputs(&t->fi, &t->m, time);
    if (s > FMU_WARNING) return s;
    if (fmu_vars_check_finite(&t->fi, "HIL outputs", &t->m.v, time) != FMU_OK) return FMU_ERROR;
    for (size_t j = 0; j < t->n_sent; j++)
        rep->values[j] = hil_get_number(&t->m.v, t->iface.outputs[t->sent[j]]);
    rep->n_values = (uint16_t)t->n_sent;
    rep->flags |= HIL_FLAG_HAS_OUTPUTS;
    return s;
}

/* Which outputs the replies carry: all, or those the CONFIG's flags name (the
 * proxy's read_outputs). 0, or -1 for a frame of another length or flags. */
static int choose_outputs(Target *t, const HilFrame *req) {
    const HilIface *f = &t->iface;
    size_t n = f->n_params + f->n_outputs;
    if (req->n_values != n && req->n_values != n + f->n_outputs) return -1;
    for (size_t i = 0; req->n_values > n && i < f->n_outputs; i++)
        if (req->values[n + i] != 0.0 && req->values[n + i] != 1.0) return -1;
    t->n_sent = 0;
    for (size_t i = 0; i < f->n_outputs; i++)
        if (req->n_values == n || req->values[n + i] == 1.0) t->sent[t->n_sent++] = (uint16_t)i;
    return 0;
}

void target_config(Target *t, const HilFrame *req, HilFrame *rep) {
    HilIface *f = &t->iface;
    FmuModel saved = t->m;
    FmuStatus s = FMU_OK;
    t->fi.last_message[0] = '\0';
    if (choose_outputs(t, req) != 0) {
        fmu_log(&t->fi, FMU_ERROR, "logStatusError",
                "CONFIG has %u values, the controller needs "
                "%zu parameters + %zu safe outputs (+ %zu flags 0 or 1: the outputs to send)",
                (unsigned)req->n_values, f->n_params, f->n_outputs, f->n_outputs);
        s = FMU_ERROR;
        t->q_in.n = t->q_out.n = 0;
        t->rel.n = 0;
    } else { /* from the values the proxy sent, as the proxy does, accepted or not */
        hil_iface_quanta(f, req->values, t->sent, t->n_sent, &t->q_in, &t->q_out);
        hil_iface_relations(f, t->sent, t->n_sent, &t->rel);
    }
    for (size_t i = 0; s == FMU_OK && i < f->n_params; i++)
        s = set_value(t, f->params[i], req->values[i]);
    size_t at = 0; /* String parameters: NUL-terminated, one after the other */
    for (size_t i = 0; s == FMU_OK && i < f->n_strings; i++) {
        size_t n = at < req->text_len ? strnlen(req->text + at, req->text_len - at) : 0;
        if (at + n >= req->text_len || n >= FMU_STRING_MAX) {
            fmu_log(&t->fi, FMU_ERROR, "logStatusError",
                    "CONFIG text does not hold String "
                    "parameter '%s'",
                    f->strings[i]->name);
            s = FMU_ERROR;
            break;
        }
        memcpy((char *)&t->m.v + f->strings[i]->offset, req->text + at, n + 1);
        at += n + 1;
    }
    if (s == FMU_OK) s = model_check(&t->fi, &t->m);
    if (s > FMU_WARNING) {
        t->m = saved; /* like fmu_access.c: a refused value leaves the old ones */
    } else {
        for (size_t i = 0; i < f->n_outputs; i++) t->safe[i] = req->values[f->n_params + i];
    }
    reply_status(t, rep, s, "parameters refused");
}

void target_init(Target *t, const HilFrame *req, HilFrame *rep) {
    t->fi.last_message[0] = '\0';
    FmuStatus s = set_inputs(t, req);
    if (s == FMU_OK) s = model_initialize(&t->fi, &t->m, req->time);
    if (s <= FMU_WARNING) {
        t->time = req->time;
        t->initialized = 1;
        FmuStatus s2 = outputs_into(t, t->time, rep);
        if (s2 > s) s = s2;
    }
    reply_status(t, rep, s, "initialization failed");
}

#ifdef HIL_NO_STEP_AHEAD /* the model drives hardware: a step made cannot be undone */
#define STEP_AHEAD_ALLOWED 0
#else
#define STEP_AHEAD_ALLOWED 1
#endif

void target_outputs(Target *t, const HilFrame *req, HilFrame *rep) {
    t->fi.last_message[0] = '\0';
    FmuStatus s = set_inputs(t, req);
    if (s == FMU_OK) s = outputs_into(t, req->time, rep);
    reply_status(t, rep, s, "computing the outputs failed");
    if (!STEP_AHEAD_ALLOWED || !(req->flags & HIL_FLAG_AHEAD) || s > FMU_WARNING || !t->initialized ||
        t->version < 2)
        return;
    /* the step the proxy's doStep will most likely ask for next, made now: its
     * status goes with these outputs (PROTOCOL.md, "Steps ahead") */
    t->before_ahead = t->m;
    t->time_before_ahead = t->time;
    t->ahead = 1;
    t->ahead_seq = req->seq;
    t->fi.last_message[0] = '\0';
    FmuStatus s1 = model_step(&t->fi, &t->m, req->ahead_t, req->h);
    t->time = req->ahead_t + req->h;
    rep->flags |= HIL_FLAG_AHEAD;
    rep->ahead_status = (uint8_t)s1;
    if (s1 > s) { /* its message, the outputs' status unchanged */
        size_t n = strlen(t->fi.last_message);
        memcpy(rep->text, t->fi.last_message, n + 1);
        rep->text_len = (uint16_t)n;
    }
}

/* Before any other request: keep the step ahead if the proxy took it, else undo it. */
static void settle_ahead(Target *t, const HilFrame *req) {
    if (!t->ahead) return;
    t->ahead = 0;
    if ((req->flags & HIL_FLAG_KEEP) && req->keep_seq == (uint8_t)t->ahead_seq) return;
    t->m = t->before_ahead;
    t->time = t->time_before_ahead;
}

void target_step(Target *t, const HilFrame *req, HilFrame *rep) {
    t->fi.last_message[0] = '\0';
    FmuStatus s = FMU_OK;
    if (!t->initialized) {
        fmu_log(&t->fi, FMU_ERROR, "logStatusError", "STEP before INIT");
        s = FMU_ERROR;
    }
    int pipelined = (req->flags & HIL_FLAG_PIPELINED) != 0;
    if (s == FMU_OK) s = set_inputs(t, req);
    if (s == FMU_OK && pipelined)
        s = outputs_into(t, req->time, rep); /* the answer to these inputs */
    if (s <= FMU_WARNING) {
        FmuStatus s1 = model_step(&t->fi, &t->m, req->time, req->h);
        if (s1 > s) s = s1;
    }
    if (s <= FMU_WARNING) {
        t->time = req->time + req->h;
        if (!pipelined) {
            FmuStatus s2 = outputs_into(t, t->time, rep);
            if (s2 > s) s = s2;
        }
    }
    reply_status(t, rep, s, "the step failed");
}

void target_handle(Target *t, const HilFrame *req, HilFrame *rep) {
    rep->version = (uint8_t)t->version;
    rep->base = t->version >= 2 && req->base;
    settle_ahead(t, req);
    switch (req->type) {
    case HIL_CONFIG: target_config(t, req, rep); break;
    case HIL_INIT: target_init(t, req, rep); break;
    case HIL_OUTPUTS: target_outputs(t, req, rep); break;
    case HIL_STEP: target_step(t, req, rep); break;
    default:
        rep->status = FMU_ERROR;
        rep->text_len = (uint16_t)snprintf(rep->text, sizeof rep->text,
                                           "unexpected frame type %u", (unsigned)req->type);
    }
}

void target_commit(Target *t, const HilFrame *req, const HilFrame *rep) {
    if (req->type == HIL_CONFIG) return; /* carries no inputs: the base stays */
    int valid = t->version >= 2 && rep->status <= FMU_WARNING &&
                (rep->flags & HIL_FLAG_HAS_OUTPUTS) && req->n_values == t->iface.n_inputs;
    if (!valid) { /* a refused request: the proxy starts again without a base */
        t->base[0].valid = t->base[1].valid = 0;
        return;
    }
    /* versions 3, 4: this exchange's history, from the base its request named (before
     * the shift below overwrites the older one) */
    static HilHistory hist_in, hist_out;
    int depth = 0;
    for (int i = 0; i < 2 && req->base; i++)
        if (t->base[i].valid && (uint8_t)t->base[i].seq == req->base_id) {
            hil_history_push(t->base[i].in, t->base[i].hist_in, t->base[i].depth,
                             t->iface.n_inputs, hist_in, &depth);
            hil_history_push(t->base[i].out, t->base[i].hist_out, t->base[i].depth, t->n_sent,
                             hist_out, &depth);
            break;
        }
    t->base[1] = t->base[0];
    t->base[0].depth = depth;
    size_t m_in = t->iface.n_inputs < HIL_PREDICT_MAX ? t->iface.n_inputs : HIL_PREDICT_MAX;
    size_t m_out = t->n_sent < HIL_PREDICT_MAX ? t->n_sent : HIL_PREDICT_MAX;
    for (int k = 0; k < depth; k++) { /* only the places that hold values */
        memcpy(t->base[0].hist_in[k], hist_in[k], m_in * sizeof(double));
        memcpy(t->base[0].hist_out[k], hist_out[k], m_out * sizeof(double));
    }
    t->base[0].valid = 1;
    t->base[0].seq = req->seq;
    memcpy(t->base[0].in, req->values, t->iface.n_inputs * sizeof(double));
    memcpy(t->base[0].out, rep->values, t->n_sent * sizeof(double));
    /* the time the model is at after the exchange, and the step it made */
    int ahead = (rep->flags & HIL_FLAG_AHEAD) != 0, stepped = req->type == HIL_STEP || ahead;
    t->base[0].time = stepped ? (ahead ? req->ahead_t : req->time) + req->h : req->time;
    t->base[0].h = stepped ? req->h : 0.0;
}

void target_bases(const Target *t, HilBase requests[2]) {
    for (int i = 0; i < 2; i++) {
        requests[i].values = t->base[i].valid ? t->base[i].in : NULL;
        requests[i].n = t->iface.n_inputs;
        requests[i].time = t->base[i].time;
        requests[i].h = t->base[i].h;
        requests[i].seq = t->base[i].seq;
        requests[i].older = i == 0 ? &requests[1] : NULL;
        requests[i].quanta = &t->q_in;
        for (int k = 0; k < (int)HIL_HISTORY; k++)
            requests[i].prev[k] = t->base[i].depth > k ? t->base[i].hist_in[k] : NULL;
        requests[i].answers = 0;
        requests[i].relations = NULL, requests[i].inputs = NULL;
    }
}

void target_reply_base(const Target *t, const HilFrame *req, HilBase *reply) {
    memset(reply, 0, sizeof *reply);
    reply->quanta = &t->q_out;
    for (int i = 0; i < 2 && req->base; i++)
        if (t->base[i].valid && (uint8_t)t->base[i].seq == req->base_id) {
            reply->values = t->base[i].out;
            reply->n = t->n_sent;
            reply->seq = t->base[i].seq;
            for (int k = 0; k < (int)HIL_HISTORY; k++)
                reply->prev[k] = t->base[i].depth > k ? t->base[i].hist_out[k] : NULL;
            reply->relations = &t->rel; /* outputs from the inputs of the request answered */
            reply->inputs = req->values;
            return;
        }
}
