/* fw_main.c - the HIL target as firmware: the controller's model code behind
 * the protocol of PROTOCOL.md on the board's UART (COBS frames delimited by
 * 0x00), with sessions, the repeated-request cache and the watchdog of the
 * Linux hil-target, and no fault injection. The controller runs through the
 * same target_glue.c; only board_<name>.c differs between boards.
 *
 * On the debug text channel (QEMU: the second UART) it reports its start,
 * every dropped frame, watchdog trips, and every FW_STATS_EVERY steps the
 * core clock ticks that requests took (see README.md, "Firmware"). */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "board.h"
#include "fw_resources.h"
#include "target_glue.h"

extern const HilKey fw_key; /* fw_key.c, generated: n = 0 unless built with a key file */

#ifndef FW_WATCHDOG_MS
#define FW_WATCHDOG_MS 100 /* as hil-target's --watchdog 0.1 */
#endif
#ifndef FW_STATS_EVERY
#define FW_STATS_EVERY 100
#endif

typedef struct {
    uint32_t n;
    uint64_t sum;
    uint32_t min, max;
} Ticks;

static struct {
    Target target;
    uint32_t session, last_seq, hello_seq;
    uint8_t welcome[HIL_MAX_FRAME]; /* a repeated HELLO gets the same WELCOME */
    size_t welcome_n;
    uint8_t last_reply[HIL_MAX_FRAME]; /* for a repeated request */
    size_t last_reply_n;
    uint64_t last_frame;
    uint64_t session_last; /* the last valid frame of the running session */
    int watchdog_tripped;
    uint64_t rng;
    Ticks step, request; /* controller step alone; a whole STEP request, decode to encode */
    Ticks period;           /* the controller's work of a step: its OUTPUTS requests' and STEP's */
    uint64_t outputs_ticks; /* the controller's work in the OUTPUTS requests since the last STEP */
    size_t others_wire;     /* the wire bytes of the OUTPUTS exchanges since the last STEP */
    unsigned others;        /* and how many */
    int looping; /* a step since the last INIT: OUTPUTS before it (the master's first read, the
                    proxy's round-trip probes) belong to initialization, not to a period */
    uint32_t steps, bad_frames, auth_failed, busy_refused;
} fw;

/* The bytes on the wire (COBS and delimiter) of the request being handled, of the
 * last reply sent but an OUTPUTS reply between steps, and of the last period's other
 * exchanges (the OUTPUTS requests and replies between the last two STEPs, both ways;
 * fw_period_exchanges of them): a rig reads its sensors as late as they let it
 * (rig_board.h, rig_sense_after). */
size_t fw_request_wire_bytes, fw_reply_wire_bytes, fw_period_wire_bytes;
unsigned fw_period_exchanges;
static size_t sent_wire_bytes; /* the last reply's */

static HilFrame req, rep;
static HilBase rx_base[2], tx_base; /* version 2: what requests and replies refer to */
static uint8_t rx[HIL_MAX_COBS], frame_buf[HIL_MAX_FRAME], tx[HIL_MAX_COBS];

static void debug(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void debug(const char *fmt, ...) {
    char line[160];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    if (n > 0) board_debug_write(line, (size_t)n < sizeof line ? (size_t)n : sizeof line - 1);
}

static void send_bytes(const uint8_t *bytes, size_t n) {
    size_t m = hil_cobs_encode(bytes, n, tx, sizeof tx);
    for (size_t i = 0; i < m; i++) board_uart_putc(tx[i]);
    board_uart_putc(0);
    sent_wire_bytes = m + 1;
}

static size_t encode_reply(uint8_t *out) {
    return hil_encode_any(&rep, &tx_base, &fw_key, out, HIL_MAX_FRAME);
}

/* A running session is taken over only after it has been silent this long. */
#define FW_TAKEOVER_MS (FW_WATCHDOG_MS > 0 ? FW_WATCHDOG_MS : 100)

static void count(Ticks *t, uint64_t d) {
    uint32_t x = d > 0xffffffffu ? 0xffffffffu : (uint32_t)d;
    if (t->n == 0 || x < t->min) t->min = x;
    if (x > t->max) t->max = x;
    t->sum += x;
    t->n++;
}

static void report(void) {
    uint32_t sm = fw.step.n ? (uint32_t)(fw.step.sum / fw.step.n) : 0;
    uint32_t rm = fw.request.n ? (uint32_t)(fw.request.sum / fw.request.n) : 0;
    debug("hil-fw stats steps=%lu step_min=%lu step_mean=%lu step_max=%lu request_mean=%lu "
          "request_max=%lu cpu_hz=%lu bad_frames=%lu auth_failed=%lu busy_refused=%lu\n",
          (unsigned long)fw.steps, (unsigned long)fw.step.min, (unsigned long)sm,
          (unsigned long)fw.step.max, (unsigned long)rm, (unsigned long)fw.request.max,
          (unsigned long)board_cpu_hz, (unsigned long)fw.bad_frames,
          (unsigned long)fw.auth_failed, (unsigned long)fw.busy_refused);
    debug("hil-fw period mean=%lu max=%lu\n",
          (unsigned long)(fw.period.n ? fw.period.sum / fw.period.n : 0),
          (unsigned long)fw.period.max);
}

static uint32_t new_session(void) {
    uint32_t id;
    do { /* xorshift64 over the clock: a new id per handshake, never 0 */
        fw.rng ^= board_ticks();
        fw.rng ^= fw.rng << 13;
        fw.rng ^= fw.rng >> 7;
        fw.rng ^= fw.rng << 17;
        id = (uint32_t)(fw.rng >> 16);
    } while ((id & 0xFFFFu) == 0 || (id & 0xFFFFu) == (fw.session & 0xFFFFu));
    return id;
}

static void hello(void) {
    Target *t = &fw.target;
    int version;
    rep.type = HIL_WELCOME;
    rep.hash = t->iface.hash;
    rep.text_len = (uint16_t)snprintf(rep.text, sizeof rep.text, "%s", FMU_MODEL_IDENTIFIER);
    uint64_t silent_ms = (board_ticks() - fw.session_last) / (board_cpu_hz / 1000u);
    if (fw.session && silent_ms <= FW_TAKEOVER_MS) {
        rep.status = FMU_ERROR;
        rep.flags = HIL_FLAG_BUSY;
        fw.busy_refused++;
        debug("hil-fw: refused a HELLO: a session is running (its last frame %lu ms ago)\n",
              (unsigned long)silent_ms);
    } else if (req.hash != t->iface.hash) {
        rep.status = FMU_ERROR;
        debug("hil-fw: refused a proxy for '%s': this firmware runs %s\n", req.text,
              FMU_MODEL_IDENTIFIER);
    } else if ((version = hil_hello_version(&req, &rep, HIL_VERSION_MAX)) == 0) {
        debug("hil-fw: refused a HELLO: %s\n", rep.text);
    } else {
        fw.session = new_session();
        fw.session_last = board_ticks();
        fw.last_seq = req.seq;
        fw.last_reply_n = 0;
        target_restart(t);
        t->version = version;
        target_bases(t, rx_base);
        rep.session = fw.session;
        fw.hello_seq = req.seq;
        fw.welcome_n = encode_reply(fw.welcome);
    }
    send_bytes(frame_buf, encode_reply(frame_buf));
}

static void handle(uint64_t t0) {
    Target *t = &fw.target;
    memset(&rep, 0, sizeof rep);
    rep.type = HIL_REPLY;
    rep.seq = req.seq;
    rep.session = req.session;
    rep.time = req.time;
    if (req.type == HIL_HELLO) {
        if (fw.session && req.seq == fw.hello_seq && req.hash == t->iface.hash)
            send_bytes(fw.welcome, fw.welcome_n);
        else hello();
        return;
    }
    if (req.session == 0 || fw.session == 0 || !hil_session_is(&req, fw.session)) {
        rep.status = FMU_ERROR;
        rep.flags = HIL_FLAG_NO_SESSION;
        rep.version = req.version;
        rep.text_len = (uint16_t)snprintf(rep.text, sizeof rep.text,
                                          "this target does not know "
                                          "session %lu: handshake again",
                                          (unsigned long)req.session);
        send_bytes(frame_buf, encode_reply(frame_buf));
        return;
    }
    fw.session_last = t0;
    if (req.seq == fw.last_seq && fw.last_reply_n > 0) {
        send_bytes(fw.last_reply, fw.last_reply_n);
        return;
    }
    if (req.seq - fw.last_seq > 0x7fffffffu || req.seq == fw.last_seq) return; /* older: drop */
    fw.last_seq = req.seq;
    if (fw.watchdog_tripped) rep.flags |= HIL_FLAG_WATCHDOG;
    fw.watchdog_tripped = 0;
    if (req.type == HIL_STEP) { /* the period this STEP ends: its other exchanges */
        fw_period_wire_bytes = fw.others_wire, fw_period_exchanges = fw.others;
        fw.others_wire = 0, fw.others = 0;
    }
    uint64_t s0 = board_ticks();
    target_handle(t, &req, &rep);
    uint64_t s1 = board_ticks();
    target_reply_base(t, &req, &tx_base);
    fw.last_reply_n = encode_reply(fw.last_reply);
    target_commit(t, &req, &rep);
    target_bases(t, rx_base);
    if (req.type == HIL_INIT)
        fw.looping = 0, fw.outputs_ticks = 0, fw.others = 0, fw.others_wire = 0;
    int other = req.type == HIL_OUTPUTS && !(rep.flags & HIL_FLAG_AHEAD) && fw.looping;
    if (other) fw.outputs_ticks += s1 - s0;
    if (req.type == HIL_STEP || (rep.flags & HIL_FLAG_AHEAD)) { /* a step, or one ahead */
        count(&fw.step, s1 - s0);
        count(&fw.period, s1 - s0 + fw.outputs_ticks);
        fw.outputs_ticks = 0;
        fw.looping = 1;
        count(&fw.request, board_ticks() - t0);
        if (++fw.steps % FW_STATS_EVERY == 0) report();
    }
    if (rep.flags & HIL_FLAG_HAS_OUTPUTS) board_actuate(rep.values, rep.n_values);
    send_bytes(fw.last_reply, fw.last_reply_n);
    if (other) fw.others_wire += fw_request_wire_bytes + sent_wire_bytes, fw.others++;
    else fw_reply_wire_bytes = sent_wire_bytes;
}

/* A firmware whose model drives hardware itself (the rig's, c_src/hil/rig/)
 * puts it in its safe state here; the controllers' have only their outputs. */
__attribute__((weak)) void fw_watchdog_safe(void) {}

static void watchdog(uint64_t now) {
    Target *t = &fw.target;
    uint64_t limit = (uint64_t)board_cpu_hz / 1000u * FW_WATCHDOG_MS;
    if (FW_WATCHDOG_MS == 0 || !t->initialized || fw.watchdog_tripped) return;
    if (now - fw.last_frame < limit) return;
    fw.watchdog_tripped = 1;
    board_actuate(t->safe, t->iface.n_outputs);
    fw_watchdog_safe();
    debug("hil-fw: watchdog: no frame for %lu ms: outputs at their safe values\n",
          (unsigned long)((now - fw.last_frame) / (board_cpu_hz / 1000u)));
}

/* One delimited COBS frame in rx[0..n): decode and answer it. */
static void frame(size_t n, uint64_t t0) {
    size_t m = n ? hil_cobs_decode(rx, n, frame_buf, sizeof frame_buf) : 0;
    HilDecode bad = m ? hil_decode_any(frame_buf, m, &fw_key, rx_base, &req) : HIL_DECODE_SHORT;
    if (bad != HIL_DECODE_OK) {
        fw.bad_frames++;
        fw.auth_failed += (uint32_t)hil_decode_is_auth(bad);
        debug("hil-fw: dropped a bad frame: %s\n", hil_decode_error(bad));
        return;
    }
    fw.last_frame = t0;
    handle(t0);
}

int main(void) {
    const char *why = "";
    board_init();
    if (target_load(&fw.target, FW_ROM_DIR, 0, &why) != 0) {
        for (;;) {
            debug("hil-fw: %s cannot run behind the HIL link: %s\n", FMU_MODEL_IDENTIFIER, why);
            for (uint64_t t = board_ticks(); board_ticks() - t < board_cpu_hz;) {
            }
        }
    }
    uint64_t h = fw.target.iface.hash;
    debug("hil-fw %s on %s interface %08lx%08lx cpu_hz %lu%s\n", FMU_MODEL_IDENTIFIER, board_name,
          (unsigned long)(h >> 32), (unsigned long)(h & 0xffffffffu), (unsigned long)board_cpu_hz,
          fw_key.n ? " MAC keyed BLAKE2s" : "");
    size_t n = 0;
    int skip = 0; /* an overlong frame: drop bytes up to the next delimiter */
    fw.last_frame = board_ticks();
    for (;;) {
        int c = board_uart_getc();
        if (c < 0) {
            watchdog(board_ticks());
            board_idle();
            continue;
        }
        if (c != 0) {
            if (n < sizeof rx) rx[n++] = (uint8_t)c;
            else skip = 1;
            continue;
        }
        if (skip) {
            fw.bad_frames++;
            debug("hil-fw: dropped a bad frame: %s\n", hil_decode_error(HIL_DECODE_LENGTH));
        } else if (n > 0) {
            fw_request_wire_bytes = n + 1;
            frame(n, board_ticks());
        }
        n = 0;
        skip = 0;
    }
}
