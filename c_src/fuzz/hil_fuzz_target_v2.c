/* hil_fuzz_target_v2.c - the version 2 sessions of hil_fuzz_target.c (--v2),
 * included by it after its wire and its proper requests: opening a session,
 * its steps (STEP, or OUTPUTS with a step ahead kept or undone), the reference
 * target every reply is compared with, and the version 2 frames injected
 * between steps (hil_fuzz_target.c's head says what each must do). */

/* The base a v2 request names (its inputs) and the one its reply names (outputs). */
static void v2_bases(const Driver *d, const HilFrame *req, HilBase *in, HilBase *out) {
    const Target *t = &d->s->target;
    memset(in, 0, sizeof *in);
    memset(out, 0, sizeof *out);
    if (!d->base.valid) return;
    int k = d->base.depth;
    *in = (HilBase){d->base.in, t->iface.n_inputs, d->base.time, d->base.h, d->base.seq, NULL, NULL,
                    {NULL, NULL, NULL}, 0, NULL, NULL};
    /* the reply's outputs: the relations are the interface's (every output is sent) */
    *out = (HilBase){d->base.out, t->iface.n_outputs, d->base.time, d->base.h, d->base.seq, NULL, NULL,
                     {NULL, NULL, NULL}, 0, &t->iface.relations, req ? req->values : NULL};
    for (int j = 0; j < k; j++) in->prev[j] = d->base.hist_in[j], out->prev[j] = d->base.hist_out[j];
}

static int same_reply(const HilFrame *a, const HilFrame *b) {
    uint8_t mask = HIL_FLAG_HAS_OUTPUTS | HIL_FLAG_AHEAD;
    if (a->status != b->status || ((a->flags ^ b->flags) & mask) || a->n_values != b->n_values ||
        ((a->flags & HIL_FLAG_AHEAD) && a->ahead_status != b->ahead_status))
        return 0;
    return a->n_values == 0 || memcmp(a->values, b->values, a->n_values * sizeof(double)) == 0;
}

/* A proper request in version 2 (against the last exchange, or now and then
 * whole), its reply decoded and compared with the reference target's. */
static void v2_request(Driver *d, HilFrame *req, HilFrame *rep) {
    static uint8_t buf[HIL_MAX_FRAME], in[HIL_MAX_FRAME];
    static HilFrame want;
    Target *t = &d->s->target;
    HilBase bin, bout;
    req->version = (uint8_t)d->version;
    req->seq = ++d->seq;
    req->session = d->session;
    req->base = d->base.valid && req->type != HIL_CONFIG && below(d, 5) != 0;
    d->whole += d->base.valid && !req->base && req->type != HIL_CONFIG;
    if (d->keep && req->type != HIL_CONFIG) {
        req->flags |= HIL_FLAG_KEEP;
        req->keep_seq = (uint8_t)d->ahead_seq;
    }
    v2_bases(d, req, &bin, &bout);
    bout.answers = req->seq; /* the reply answers this request (version 4: its low 8 bits) */
    size_t n = hil_encode_v2(req, req->base ? &bin : NULL, &d->key, buf, sizeof buf);
    if (n == 0) fail(d, "driver: a version 2 request does not encode");
    remember(d, buf, n);
    memcpy(d->last_req, buf, n);
    d->last_req_n = n;
    long bad = d->s->bad_frames;
    send_frame(d, buf, n);
    pump(d);
    if (d->s->bad_frames != bad) fail(d, "a valid version 2 request was counted as a bad frame");
    size_t m;
    if (!next_reply(d, in, &m)) fail(d, "no reply to version 2 request type %u", req->type);
    HilDecode e = hil_decode_v2(in, m, &d->key, req->base ? &bout : NULL, rep);
    if (e != HIL_DECODE_OK)
        fail(d, "the reply to version 2 type %u does not decode: %s", req->type, hil_decode_error(e));
    if (rep->seq != req->seq || !hil_session_is(rep, d->session) || rep->base != req->base)
        fail(d, "version 2 reply seq %u session %u base %d to seq %u", rep->seq, rep->session,
             rep->base, req->seq);
    memcpy(d->last_reply, in, m);
    d->last_reply_n = m;
    if (next_reply(d, in, &m)) fail(d, "two replies to one version 2 request");
    memset(&want, 0, sizeof want);
    target_handle(&d->ref, req, &want); /* the reference: the same request, no wire */
    target_commit(&d->ref, req, &want);
    if (!same_reply(rep, &want))
        fail(d, "version 2 type %u at t = %.17g: the reply (status %u, %u values) is not the "
             "reference target's (status %u, %u values)",
             req->type, req->time, rep->status, rep->n_values, want.status, want.n_values);
    if (rep->status > FMU_WARNING)
        fail(d, "version 2 request type %u refused: %s", req->type, rep->text);
    if (req->type != HIL_CONFIG) d->keep = 0;
    if (req->type == HIL_CONFIG || !(rep->flags & HIL_FLAG_HAS_OUTPUTS)) return;
    int ahead = (rep->flags & HIL_FLAG_AHEAD) != 0, stepped = req->type == HIL_STEP || ahead;
    /* versions 3, 4: its history is the base it was made on, and the ones before that */
    int depth = d->base.depth;
    hil_history_push(req->base ? d->base.in : NULL, d->base.hist_in, depth, t->iface.n_inputs,
                     d->base.hist_in, &d->base.depth);
    hil_history_push(req->base ? d->base.out : NULL, d->base.hist_out, depth, t->iface.n_outputs,
                     d->base.hist_out, &depth);
    d->base.older_valid = d->base.valid;
    d->base.valid = 1;
    d->base.older_seq = d->base.seq;
    d->base.seq = req->seq;
    memcpy(d->base.in, req->values, t->iface.n_inputs * sizeof(double));
    memcpy(d->base.out, rep->values, t->iface.n_outputs * sizeof(double));
    d->base.time = stepped ? (ahead ? req->ahead_t : req->time) + req->h : req->time;
    d->base.h = stepped ? req->h : 0.0;
    d->ahead = ahead;
    d->ahead_seq = req->seq;
}

static void v2_inputs(Driver *d, HilFrame *req, uint8_t type) {
    Target *t = &d->s->target;
    memset(req, 0, sizeof *req);
    req->type = type;
    req->time = d->t;
    for (size_t i = 0; i < t->iface.n_inputs; i++)
        req->values[i] = d->inputs.values[i];
    req->n_values = (uint16_t)t->iface.n_inputs;
}

static void v2_open(Driver *d, const WmFrame *config) {
    static HilFrame req, rep;
    Target *t = &d->s->target;
    target_restart(&d->ref);
    d->ref.version = d->version;
    d->base.valid = d->base.older_valid = d->ahead = d->keep = d->base.depth = 0;
    memset(&req, 0, sizeof req);
    req.type = HIL_CONFIG;
    memcpy(req.values, config->values, config->n_values * sizeof(double));
    req.n_values = (uint16_t)config->n_values;
    memcpy(req.text, config->text, config->text_len);
    req.text_len = (uint16_t)config->text_len;
    v2_request(d, &req, &rep);
    memset(&d->inputs, 0, sizeof d->inputs);
    for (size_t i = 0; i < t->iface.n_inputs; i++)
        d->inputs.values[i] = hil_get_number(&t->m.v, t->iface.inputs[i]);
    d->inputs.n_values = (unsigned)t->iface.n_inputs;
    d->t = 0.0;
    v2_inputs(d, &req, HIL_INIT);
    v2_request(d, &req, &rep);
}

/* One step: a STEP, or an OUTPUTS with a step ahead, kept by the next request
 * (the proxy's doStep took it) or not (then undone, and stepped as a STEP). */
static void v2_step(Driver *d) {
    static HilFrame req, rep;
    double h = 0.012;
    if (below(d, 3) == 0) /* new inputs: u moves, the flag toggles */
        d->inputs.values[0] = (double)(int64_t)(rnd(d) % 2001) / 1000.0 - 1.0,
        d->inputs.values[1] = (double)below(d, 2);
    if (below(d, 2)) {
        v2_inputs(d, &req, HIL_OUTPUTS);
        req.flags = HIL_FLAG_AHEAD;
        req.h = h;
        req.ahead_t = d->t;
        v2_request(d, &req, &rep);
        if (!(rep.flags & HIL_FLAG_AHEAD)) fail(d, "no step ahead in a version 2 session");
        if (below(d, 3) != 0) { /* taken: the next request keeps it */
            d->keep = 1;
            d->t += h;
            d->steps++;
            d->kept++;
            return;
        }
        d->undone++;
    }
    v2_inputs(d, &req, HIL_STEP);
    req.h = h;
    v2_request(d, &req, &rep);
    if (rep.n_values != d->s->target.iface.n_outputs) fail(d, "STEP reply without the outputs");
    d->t += h;
    d->steps++;
}

typedef enum { V2_BAD, V2_NO_SESSION, V2_REPLAY_LAST, V2_REPLAY_OLD, V2_BUSY } V2Expect;

/* One injected frame for a version 2 session, and what the target must do. */
static V2Expect v2_mutate(Driver *d, uint8_t *out, size_t *n) {
    static HilFrame f;
    Target *t = &d->s->target;
    size_t pick = below(d, (size_t)d->n_hist), sn = d->hist_n[pick];
    memcpy(out, d->hist[pick], sn);
    *n = sn;
    switch (below(d, 8)) {
    case 0: { /* 1..8 bit flips, CRC left as it was */
        int k = 1 + (int)below(d, 8);
        for (int i = 0; i < k; i++) {
            size_t bit = below(d, sn * 8);
            out[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        }
        return V2_BAD;
    }
    case 1: *n = below(d, sn); return V2_BAD; /* cut */
    case 2: { /* a step named against a base the target does not hold */
        uint32_t fake;
        do fake = (uint32_t)rnd(d);
        while ((d->base.valid && (uint8_t)fake == (uint8_t)d->base.seq) ||
               (d->base.older_valid && (uint8_t)fake == (uint8_t)d->base.older_seq));
        static double vals[HIL_IFACE_MAX];
        HilBase b = {vals, t->iface.n_inputs, d->t, 0.012, fake, NULL, NULL, {NULL, NULL, NULL}, 0, NULL, NULL};
        v2_inputs(d, &f, HIL_STEP);
        f.version = (uint8_t)d->version, f.base = 1, f.h = 0.012;
        f.seq = d->seq + 1 + (uint32_t)below(d, 4);
        f.session = d->session;
        *n = hil_encode_v2(&f, &b, &d->key, out, HIL_MAX_FRAME);
        return V2_BAD;
    }
    case 3: { /* a version 2 request of another session (its low 16 bits differ) */
        v2_inputs(d, &f, HIL_CONFIG + (uint8_t)below(d, 4));
        f.version = (uint8_t)d->version, f.seq = (uint32_t)rnd(d), f.h = 0.012;
        do f.session = (uint32_t)rnd(d);
        while ((f.session & 0xFFFFu) == (d->session & 0xFFFFu));
        *n = hil_encode_v2(&f, NULL, &d->key, out, HIL_MAX_FRAME);
        return V2_NO_SESSION;
    }
    case 4: { /* keyed with another key, or without a MAC on a keyed link */
        HilKey other = {{0}, d->key.n ? (below(d, 2) ? HIL_KEY_MAX : 0) : HIL_KEY_MAX};
        for (size_t i = 0; i < other.n; i++) other.bytes[i] = (uint8_t)rnd(d);
        v2_inputs(d, &f, HIL_STEP);
        f.version = (uint8_t)d->version, f.seq = d->seq + 1, f.h = 0.012, f.session = d->session;
        *n = hil_encode_v2(&f, NULL, &other, out, HIL_MAX_FRAME);
        return V2_BAD;
    }
    case 5: /* the last request again: its cached reply */
        memcpy(out, d->last_req, d->last_req_n);
        *n = d->last_req_n;
        return V2_REPLAY_LAST;
    case 6: /* an older request of this session: dropped without a word */
        if ((sn == d->last_req_n && memcmp(out, d->last_req, sn) == 0) ||
            (d->hist[pick][0] != (HIL_V2_TAG | HIL_STEP) &&
             (d->hist[pick][0] & 0xF7u) != (HIL_V3_TAG | HIL_STEP) &&
             (d->hist[pick][0] & 0xF7u) != (HIL_V4_TAG | HIL_STEP)))
            return v2_mutate(d, out, n);
        return V2_REPLAY_OLD;
    default: { /* another proxy's HELLO (version 1, as every HELLO) while the session runs */
        WmFrame w;
        memset(&w, 0, sizeof w);
        w.type = HIL_HELLO;
        w.seq = (uint32_t)rnd(d);
        w.h_bits = t->iface.hash;
        w.flags = HIL_FLAG_V2;
        *n = wm_build(&w, out);
        d->s->session_last = d->heard = hil_now();
        return V2_BUSY;
    }
    }
}

static void v2_inject(Driver *d) {
    static uint8_t buf[HIL_MAX_FRAME * 2], in[HIL_MAX_FRAME];
    static HilFrame probe;
    size_t n, m;
    V2Expect e = v2_mutate(d, buf, &n);
    HilBase bin, bout, older;
    v2_bases(d, NULL, &bin, &bout);
    older = bin, older.seq = d->base.older_seq; /* the bases the target holds (their */
    if (d->base.older_valid) bin.older = &older; /* values do not matter here) */
    if (e == V2_BAD && n > 0 && (hil_decode_v2(buf, n, &d->key, &bin, &probe) == HIL_DECODE_OK ||
                                 hil_decode_keyed(buf, n, &d->key, &(HilFrame){0}) == HIL_DECODE_OK))
        return; /* a mutation that still reads as a valid frame: not sent, it would act */
    long before = d->s->bad_frames;
    send_frame(d, buf, n);
    pump(d);
    d->injected++;
    /* an older request is dropped unread when it names a base the target let go */
    long want_bad = e == V2_BAD ||
                    (e == V2_REPLAY_OLD && hil_decode_v2(buf, n, &d->key, d->base.valid ? &bin : NULL,
                                                         &probe) != HIL_DECODE_OK);
    d->expected_bad += want_bad;
    if (d->s->bad_frames - before != want_bad) {
        HilDecode why = hil_decode_any(buf, n, &d->key, d->s->link.rx_base, &probe);
        fail(d, "version 2 mutation %d: the target counted %ld bad frames, expected %ld (%s)",
             (int)e, d->s->bad_frames - before, want_bad, hil_decode_error(why));
    }
    int replies = 0, taken = 0;
    while (next_reply(d, in, &m)) {
        replies++;
        HilFrame r;
        WmFrame w;
        if (e == V2_BUSY && wm_parse(in, m, &w) && stalled_past_takeover(d, &w)) {
            taken = 1;
            continue;
        }
        if (e == V2_BAD) fail(d, "the target answered a bad version 2 frame");
        if (e == V2_REPLAY_OLD) fail(d, "the target answered an old request again");
        if (e == V2_REPLAY_LAST && (m != d->last_reply_n || memcmp(in, d->last_reply, m) != 0))
            fail(d, "the last version 2 request again got a reply other than the cached one");
        if (e == V2_NO_SESSION &&
            (hil_decode_any(in, m, &d->key, NULL, &r) != HIL_DECODE_OK || !(r.flags & HIL_FLAG_NO_SESSION)))
            fail(d, "a version 2 frame of another session got a reply without NO_SESSION");
        if (e == V2_BUSY && (hil_decode_keyed(in, m, &d->key, &r) != HIL_DECODE_OK ||
                             r.type != HIL_WELCOME || !(r.flags & HIL_FLAG_BUSY)))
            fail(d, "a HELLO while the version 2 session ran was not refused as busy");
    }
    int want = e == V2_BAD || e == V2_REPLAY_OLD ? 0 : 1;
    if (replies != want) fail(d, "%d replies to version 2 mutation %d, expected %d", replies, (int)e, want);
    if (!want_bad) d->valid_injected++;
    if (taken) reopen_after_stall(d);
    else if (e == V2_BUSY) d->busy++;
}
