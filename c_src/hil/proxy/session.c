/* session.c - the generic HIL proxy's session with its target: the link opened,
 * HELLO and CONFIG, the handshake again after a restart, and what each failure is
 * named. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "keyfile.h"

#include "proxy.h"

static void link_signature(const FmuModel *m, char *out, size_t n) {
    snprintf(out, n, "%d|%s|%d|%s|%d|%s", (int)m->v.transport, m->v.host, (int)m->v.port,
             m->v.device, (int)m->v.baud, m->v.key_file);
}

int proxy_open_link(FmuModel *m, Slot *s, char *why, size_t n) {
    char sig[sizeof s->opened_with];
    link_signature(m, sig, sizeof sig);
    if (s->open && strcmp(sig, s->opened_with) == 0) return 0;
    hil_link_close(&s->link);
    s->open = 0;
    s->session = 0;
    int rc = m->v.transport == HilTransport_udp
                 ? hil_udp_client(&s->link, m->v.host, (int)m->v.port, why, n)
                 : hil_serial_open(&s->link, m->v.device, (int)m->v.baud, why, n);
    if (rc != 0) return -1;
    if (m->v.key_file[0] && hil_key_file(&s->link.key, m->v.key_file, why, n) != 0) {
        hil_link_close(&s->link);
        return -1;
    }
    s->open = 1;
    /* A fresh start per link: the target takes a HELLO with the sequence number of
     * the one it answered last for a repeat, so two links must not both start at 1. */
    s->seq = (uint32_t)(uint64_t)(hil_now() * 1e9) ^ (uint32_t)(uintptr_t)s;
    snprintf(s->opened_with, sizeof s->opened_with, "%s", sig);
    return 0;
}

void proxy_describe_failure(const FmuModel *m, const Slot *s, Ex e, int err, const char *what,
                            char *why, size_t n) {
    const char *where = s->link.where;
    if (e == EX_MISSED && s->link.other_version)
        snprintf(why, n,
                 "no valid reply to %s from the hil-target at %.300s: it answers in protocol "
                 "version %d, this proxy speaks versions %u to %d: use a target and a proxy "
                 "built from the same sources",
                 what, where, s->link.other_version, HIL_VERSION, (int)m->v.protocol);
    else if (e == EX_MISSED && m->s.auth_failed_total > 0)
        snprintf(why, n,
                 "no valid reply to %s from the hil-target at %.300s within the deadline; %d "
                 "frames came without a valid MAC: %s",
                 what, where, (int)m->s.auth_failed_total,
                 m->v.key_file[0] ? "the target has another key (or none): give both the same "
                                    "key file"
                                  : "the target has a key: set 'key_file' to the same key file");
    else if (e == EX_MISSED)
        snprintf(why, n,
                 "no valid reply to %s from the hil-target at %.300s within the deadline%s", what,
                 where,
                 m->v.key_file[0] || m->s.have_out ? ""
                                                   : " (a target started with --key-file drops "
                                                     "frames without its MAC: then set "
                                                     "'key_file')");
    else if (e == EX_BUSY)
        snprintf(why, n,
                 "the hil-target at %.300s refused the handshake: another proxy's session is "
                 "running there, and a session is taken over only after it has been silent "
                 "longer than the target's watchdog",
                 where);
    else if (e == EX_NO_SESSION)
        snprintf(why, n,
                 "the hil-target at %.300s restarted (it does not know this session): the "
                 "proxy handshakes again and the controller restarts from its initial state",
                 where);
    else if (err == ECONNREFUSED)
        snprintf(why, n,
                 "nobody listens at %.300s: start `hil-target-%.100s --udp %d` (or check 'host' "
                 "and 'port')",
                 where, m->v.hil_controller, (int)m->v.port);
    else if (s->link.serial && (err == EIO || err == ENXIO || err == ENODEV || err == EBADF))
        snprintf(why, n,
                 "serial device '%.300s' is gone (%s): check the cable; the proxy reopens it",
                 m->v.device, strerror(err));
    else snprintf(why, n, "%s failed on %.300s: %s", what, where, strerror(err));
}

/* HELLO: a new session on a target that runs the same interface. */
Ex proxy_hello(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n) {
    HilFrame req, rep;
    int err = 0;
    memset(&req, 0, sizeof req);
    req.type = HIL_HELLO;
    req.hash = proxy_iface()->hash;
    if (m->v.protocol >= 2) req.flags = HIL_FLAG_V2; /* a version 1 target ignores both */
    req.values[0] = 1.0;
    req.values[1] = (double)m->v.protocol;
    req.n_values = 2;
    req.text_len = (uint16_t)snprintf(req.text, sizeof req.text, "%s", m->v.hil_controller);
    Ex e = proxy_exchange(m, s, &req, &rep, deadline, resend, &err);
    if (e == EX_REFUSED && rep.hash == proxy_iface()->hash) {
        snprintf(why, n, "the hil-target at %.300s refused the handshake: %.600s", s->link.where,
                 rep.text);
        return e;
    }
    if (e == EX_REFUSED) {
        snprintf(why, n,
                 "interface mismatch: this proxy forwards %.100s (interface %016llx) but the "
                 "hil-target at %.300s runs %.100s (interface %016llx): start hil-target-%.100s "
                 "there",
                 m->v.hil_controller, (unsigned long long)proxy_iface()->hash, s->link.where,
                 rep.text, (unsigned long long)rep.hash, m->v.hil_controller);
        return e;
    }
    if (e != EX_OK) {
        proxy_describe_failure(m, s, e, err, "the handshake", why, n);
        return e;
    }
    s->session = rep.session;
    s->never_ahead = 0; /* perhaps another target */
    s->warned_moving = 0;
    s->version = hil_welcome_version(&rep, m->v.protocol);
    if (s->version == 0) {
        snprintf(why, n, "the hil-target at %.300s opened a session in protocol version %.0f, "
                 "above the %d this proxy offered (its parameter protocol)", s->link.where,
                 rep.n_values ? rep.values[0] : 0.0, m->v.protocol);
        return EX_REFUSED;
    }
    s->link.rx_version = s->version == 1 ? 1 : 0;
    s->has_base = 0;
    s->late.valid = 0;
    s->q_in.n = s->q_out.n = 0;
    s->rel.n = 0;
    s->ahead = s->keep = 0;
    m->v.protocol_version = s->version;
    return EX_OK;
}

/* read_outputs: the outputs that cross the link, in interface order (empty: all). */
static int select_outputs(const FmuModel *m, Slot *s, char *why, size_t n) {
    const HilIface *f = proxy_iface();
    uint8_t want[HIL_IFACE_MAX] = {0};
    int any = 0;
    for (const char *p = m->v.read_outputs; *p;) {
        size_t len = strcspn(p, ", \t");
        if (len == 0) {
            p++;
            continue;
        }
        size_t i = 0;
        while (i < f->n_outputs &&
               !(strlen(f->outputs[i]->name) == len && strncmp(f->outputs[i]->name, p, len) == 0))
            i++;
        if (i == f->n_outputs) {
            int at = snprintf(why, n, "read_outputs: '%.*s' is not an output of %s; its outputs:",
                              (int)(len > 100 ? 100 : len), p, m->v.hil_controller);
            for (size_t j = 0; j < f->n_outputs && at > 0 && (size_t)at < n; j++)
                at += snprintf(why + at, n - (size_t)at, " %s", f->outputs[j]->name);
            return -1;
        }
        want[i] = 1;
        any = 1;
        p += len;
    }
    if (any && f->n_params + 2u * f->n_outputs > HIL_MAX_VALUES) {
        snprintf(why, n, "read_outputs: %zu parameters and twice %zu outputs do not fit one CONFIG "
                 "frame (%u values): leave read_outputs empty", f->n_params, f->n_outputs,
                 HIL_MAX_VALUES);
        return -1;
    }
    s->n_sent = 0;
    for (size_t i = 0; i < f->n_outputs; i++)
        if (!any || want[i]) s->sent[s->n_sent++] = (uint16_t)i;
    return 0;
}

/* all_outputs: send no choice of outputs (a target older than read_outputs refused it). */
static Ex config_as(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n,
                    int all_outputs) {
    const HilIface *f = proxy_iface();
    HilFrame req, rep;
    int err = 0;
    uint8_t sent[HIL_IFACE_MAX] = {0};
    memset(&req, 0, sizeof req);
    req.type = HIL_CONFIG;
    if (select_outputs(m, s, why, n) != 0) return EX_REFUSED;
    if (all_outputs)
        for (s->n_sent = 0; s->n_sent < f->n_outputs; s->n_sent++) s->sent[s->n_sent] = (uint16_t)s->n_sent;
    for (size_t j = 0; j < s->n_sent; j++) sent[s->sent[j]] = 1;
    for (size_t i = 0; i < f->n_params; i++) req.values[i] = hil_get_number(&m->v, f->params[i]);
    for (size_t i = 0; i < f->n_outputs; i++) {
        const FmuVarInfo *safe = fmu_var_find(HIL_VR_SAFE + f->outputs[i]->vr);
        req.values[f->n_params + i] = safe ? hil_get_number(&m->v, safe) : 0.0;
        if (!sent[i]) m->s.out[i] = req.values[f->n_params + i]; /* what it shows instead */
    }
    req.n_values = (uint16_t)(f->n_params + f->n_outputs);
    if (s->n_sent < f->n_outputs) { /* and which outputs the replies carry: 1 or 0 each */
        for (size_t i = 0; i < f->n_outputs; i++) req.values[req.n_values + i] = sent[i];
        req.n_values = (uint16_t)(req.n_values + f->n_outputs);
    }
    size_t at = 0;
    for (size_t i = 0; i < f->n_strings; i++) {
        const char *str = (const char *)&m->v + f->strings[i]->offset;
        size_t len = strlen(str) + 1;
        if (at + len > HIL_MAX_TEXT) {
            snprintf(why, n, "the String parameters are longer than %u bytes together",
                     HIL_MAX_TEXT);
            return EX_REFUSED;
        }
        memcpy(req.text + at, str, len);
        at += len;
    }
    req.text_len = (uint16_t)at;
    /* the target computes its quanta from these values as it reads them, so do we
     * (the parameters they use are fixed: a CONFIG again sends the same) */
    hil_iface_quanta(f, req.values, s->sent, s->n_sent, &s->q_in, &s->q_out);
    hil_iface_relations(f, s->sent, s->n_sent, &s->rel);
    Ex e = proxy_exchange(m, s, &req, &rep, deadline, resend, &err);
    if (e == EX_REFUSED && s->n_sent < f->n_outputs) { /* perhaps a target without the choice */
        e = config_as(m, s, deadline, resend, why, n, 1);
        if (e == EX_OK)
            snprintf(why, n, "the hil-target takes no choice of outputs (a target built before "
                     "read_outputs): every output crosses the link");
        return e;
    }
    if (e == EX_REFUSED)
        snprintf(why, n, "the hil-target refused the parameters: %.1024s", rep.text);
    else if (e != EX_OK) proxy_describe_failure(m, s, e, err, "the parameters (CONFIG)", why, n);
    else why[0] = '\0';
    return e;
}

Ex proxy_config(FmuModel *m, Slot *s, double deadline, double resend, char *why, size_t n) {
    return config_as(m, s, deadline, resend, why, n, 0);
}

FmuStatus proxy_check_link_parameters(FmuInstance *fi, const FmuModel *m) {
    const char *why = NULL;
    if (proxy_iface()->hash == 0) why = "the controller's interface cannot cross the link";
    else if (!(m->v.deadline > 0.0 && m->v.deadline <= 10.0))
        why = "'deadline' must be in (0, 10] s";
    else if (!(m->v.setup_timeout > 0.0 && m->v.setup_timeout <= 600.0))
        why = "'setup_timeout' must be in (0, 600] s";
    else if (m->v.transport == HilTransport_udp && m->v.host[0] == '\0')
        why = "'host' is empty: give the target's address, e.g. 127.0.0.1";
    else if (m->v.transport == HilTransport_serial && m->v.device[0] == '\0')
        why = "'device' is empty: give the serial port, e.g. /dev/ttyACM0";
    else if (m->v.transport == HilTransport_serial && !hil_baud_supported((int)m->v.baud))
        why = "'baud' must be one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600";
    if (!why) return FMU_OK;
    fmu_error(fi,
              "bad parameter: %s (deadline = %g, setup_timeout = %g, host = '%s', port = %d, "
              "device = '%s', baud = %d)",
              why, m->v.deadline, m->v.setup_timeout, m->v.host, (int)m->v.port, m->v.device,
              (int)m->v.baud);
    return FMU_ERROR;
}

int proxy_resync(FmuModel *m, Slot *s, double t, double deadline, char *why, size_t n) {
    FmuStatus status;
    if (proxy_open_link(m, s, why, n) != 0) return -1;
    s->session = 0;
    if (proxy_hello(m, s, deadline, 0.0, why, n) != EX_OK) return -1;
    if (proxy_config(m, s, deadline, 0.0, why, n) != EX_OK) return -1;
    if (proxy_with_inputs(m, s, HIL_INIT, t, 0.0, deadline, 0.0, why, n, &status) != EX_OK) return -1;
    m->s.need_sync = 0;
    m->s.resync_total++;
    return 0;
}
