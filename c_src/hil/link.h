/* link.h - one HIL link: a UDP socket (one frame per datagram) or a serial
 * port (termios, raw 8N1, COBS frames delimited by 0x00). Used by the proxy
 * (client) and by hil-target (server). Every wait has an absolute deadline. */
#ifndef HIL_LINK_H
#define HIL_LINK_H

#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

typedef struct {
    int fd;
    int serial;              /* 1: byte stream with COBS framing */
    int server;              /* UDP: reply to the last sender */
    unsigned char peer[128]; /* struct sockaddr_storage of the last sender */
    unsigned peer_len;
    uint8_t rx[HIL_MAX_COBS]; /* serial: bytes of a frame not yet delimited */
    size_t rx_len;
    int rx_skip;     /* serial: drop bytes up to the next delimiter (overlong) */
    char where[320]; /* "udp 127.0.0.1:47012" or "serial /dev/ttyACM0" for messages */
    uint64_t wire_bytes; /* bytes sent and received (serial: COBS and delimiters) */
    int other_version;   /* the version byte of the last frame dropped for its version */
    int rx_version;      /* 1: a version 1 session, where a version 2 frame is not a frame
                            (bad magic); 0: both (before HELLO, or a version 2 session) */
    HilBase tx_base;    /* version 2: what frames sent refer to (PROTOCOL.md) */
    HilBase rx_base[2]; /* and the bases received frames may name ([0] chains to [1]) */
    HilKey key;      /* n > 0: every frame sent carries a MAC, and only frames with a valid one
                        are taken (set it after opening: the open functions clear the link) */
} HilLink;

typedef enum {
    HIL_RECV_FRAME = 1,   /* a frame decoded into *f */
    HIL_RECV_TIMEOUT = 0, /* nothing before the deadline */
    HIL_RECV_BAD = -2,    /* bytes arrived that are no valid frame (*bad says why) */
    HIL_RECV_ERROR = -1   /* the link failed: errno says why (ECONNREFUSED, EIO, ...) */
} HilRecv;

double hil_now(void); /* monotonic clock, s */
void hil_link_init(HilLink *l);
int hil_udp_client(HilLink *l, const char *host, int port, char *err, size_t n);
int hil_udp_server(HilLink *l, const char *host, int port, char *err, size_t n);
int hil_serial_open(HilLink *l, const char *device, int baud, char *err, size_t n);
int hil_serial_fd(HilLink *l, int fd, int baud, char *err, size_t n); /* an open fd */
void hil_link_close(HilLink *l);
int hil_baud_supported(int baud);
/* 1 when every address host names is a loopback one (127.0.0.0/8, ::1). */
int hil_is_loopback(const char *host);

/* The bytes of a frame as this link sends it (with the MAC when it has a key). */
size_t hil_link_encode(const HilLink *l, const HilFrame *f, uint8_t *out, size_t cap);
int hil_link_send(HilLink *l, const HilFrame *f, double deadline);
int hil_link_send_bytes(HilLink *l, const uint8_t *frame, size_t n, double deadline);
HilRecv hil_link_recv(HilLink *l, HilFrame *f, double deadline, HilDecode *bad);

#endif
