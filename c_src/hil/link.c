/* link.c - UDP and serial transports of the HIL protocol. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "link.h"

double hil_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void hil_link_init(HilLink *l) {
    memset(l, 0, sizeof *l);
    l->fd = -1;
}

void hil_link_close(HilLink *l) {
    if (l->fd >= 0) close(l->fd);
    l->fd = -1;
    l->rx_len = 0;
    l->rx_skip = 0;
}

static int set_nonblocking(int fd) {
    int fl = fcntl(fd, F_GETFL);
    return fl < 0 ? -1 : fcntl(fd, F_SETFL, fl | O_NONBLOCK);
}

static int udp_open(HilLink *l, const char *host, int port, int server, char *err, size_t n) {
    char service[16];
    struct addrinfo hints, *res = NULL;
    hil_link_init(l);
    snprintf(l->where, sizeof l->where, "udp %s:%d", host, port);
    snprintf(service, sizeof service, "%d", port);
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = server ? AI_PASSIVE : 0;
    int rc = getaddrinfo(host, service, &hints, &res);
    if (rc != 0) {
        snprintf(err, n, "host '%s' cannot be resolved: %s", host, gai_strerror(rc));
        return -1;
    }
    int fd = socket(res->ai_family, res->ai_socktype, res->ai_protocol);
    if (fd < 0 ||
        (server ? bind(fd, res->ai_addr, res->ai_addrlen)
                : connect(fd, res->ai_addr, res->ai_addrlen)) != 0 ||
        set_nonblocking(fd) != 0) {
        snprintf(err, n, "%s %s: %s", server ? "cannot listen on" : "cannot open", l->where,
                 strerror(errno));
        if (fd >= 0) close(fd);
        freeaddrinfo(res);
        return -1;
    }
    freeaddrinfo(res);
    l->fd = fd;
    l->server = server;
    return 0;
}

int hil_is_loopback(const char *host) {
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = AI_PASSIVE;
    if (getaddrinfo(host, "0", &hints, &res) != 0) return 0;
    int all = res != NULL;
    for (struct addrinfo *a = res; a; a = a->ai_next) {
        if (a->ai_family == AF_INET) {
            const uint8_t *ip = (const uint8_t *)&((struct sockaddr_in *)a->ai_addr)->sin_addr;
            all = all && ip[0] == 127;
        } else if (a->ai_family == AF_INET6) {
            const struct in6_addr *ip = &((struct sockaddr_in6 *)a->ai_addr)->sin6_addr;
            all = all && IN6_IS_ADDR_LOOPBACK(ip);
        } else {
            all = 0;
        }
    }
    freeaddrinfo(res);
    return all;
}

int hil_udp_client(HilLink *l, const char *host, int port, char *err, size_t n) {
    return udp_open(l, host, port, 0, err, n);
}

int hil_udp_server(HilLink *l, const char *host, int port, char *err, size_t n) {
    return udp_open(l, host, port, 1, err, n);
}

static speed_t speed_of(int baud) {
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return B0;
    }
}

int hil_baud_supported(int baud) { return speed_of(baud) != B0; }

/* Raw 8N1, no flow control, no echo, no line editing: bytes pass unchanged. */
int hil_serial_fd(HilLink *l, int fd, int baud, char *err, size_t n) {
    struct termios t;
    l->fd = fd;
    l->serial = 1;
    if (!hil_baud_supported(baud)) {
        snprintf(err, n,
                 "baud %d is not supported: use 9600, 19200, 38400, 57600, 115200, "
                 "230400, 460800 or 921600",
                 baud);
        hil_link_close(l);
        return -1;
    }
    if (tcgetattr(fd, &t) != 0) {
        snprintf(err, n, "%s is not a serial port (tcgetattr: %s)", l->where, strerror(errno));
        hil_link_close(l);
        return -1;
    }
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON |
                             IXOFF | IXANY);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
    t.c_cflag |= CS8 | CREAD | CLOCAL;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    if (cfsetispeed(&t, speed_of(baud)) != 0 || cfsetospeed(&t, speed_of(baud)) != 0 ||
        tcsetattr(fd, TCSANOW, &t) != 0 || set_nonblocking(fd) != 0) {
        snprintf(err, n, "cannot configure %s at %d baud: %s", l->where, baud, strerror(errno));
        hil_link_close(l);
        return -1;
    }
    tcflush(fd, TCIOFLUSH); /* bytes of an earlier session are not ours */
    return 0;
}

int hil_serial_open(HilLink *l, const char *device, int baud, char *err, size_t n) {
    hil_link_init(l);
    snprintf(l->where, sizeof l->where, "serial %s", device);
    int fd = open(device, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        snprintf(err, n, "cannot open serial device '%s': %s", device, strerror(errno));
        return -1;
    }
    return hil_serial_fd(l, fd, baud, err, n);
}

/* Wait until fd is readable (or writable) or the deadline passes: 1, 0 or -1. */
static int wait_fd(int fd, int for_write, double deadline) {
    for (;;) {
        double left = deadline - hil_now();
        if (left < 0.0) left = 0.0;
        if (fd >= FD_SETSIZE) {
            errno = EBADF;
            return -1;
        }
        fd_set set;
        FD_ZERO(&set);
        FD_SET(fd, &set);
        struct timespec ts;
        ts.tv_sec = (time_t)left;
        ts.tv_nsec = (long)((left - (double)ts.tv_sec) * 1e9);
        int rc = pselect(fd + 1, for_write ? NULL : &set, for_write ? &set : NULL, NULL, &ts, NULL);
        if (rc >= 0) return rc > 0;
        if (errno != EINTR) return -1;
    }
}

static int write_all(HilLink *l, const uint8_t *p, size_t n, double deadline) {
    while (n > 0) {
        ssize_t w = write(l->fd, p, n);
        if (w > 0) {
            p += w;
            n -= (size_t)w;
            l->wire_bytes += (uint64_t)w;
            continue;
        }
        if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return -1;
        int rc = wait_fd(l->fd, 1, deadline);
        if (rc <= 0) {
            if (rc == 0) errno = ETIMEDOUT;
            return -1;
        }
    }
    return 0;
}

int hil_link_send_bytes(HilLink *l, const uint8_t *frame, size_t n, double deadline) {
    if (l->fd < 0) {
        errno = ENOTCONN;
        return -1;
    }
    if (l->serial) {
        uint8_t buf[HIL_MAX_COBS];
        size_t m = hil_cobs_encode(frame, n, buf, sizeof buf - 1);
        if (m == 0) {
            errno = EMSGSIZE;
            return -1;
        }
        buf[m++] = 0;
        return write_all(l, buf, m, deadline);
    }
    ssize_t w;
    do {
        w = l->server ? sendto(l->fd, frame, n, 0, (const struct sockaddr *)l->peer, l->peer_len)
                      : send(l->fd, frame, n, 0);
    } while (w < 0 && errno == EINTR);
    if (w > 0) l->wire_bytes += (uint64_t)w;
    return w == (ssize_t)n ? 0 : -1;
}

size_t hil_link_encode(const HilLink *l, const HilFrame *f, uint8_t *out, size_t cap) {
    return hil_encode_any(f, &l->tx_base, &l->key, out, cap);
}

int hil_link_send(HilLink *l, const HilFrame *f, double deadline) {
    uint8_t buf[HIL_MAX_FRAME];
    size_t n = hil_link_encode(l, f, buf, sizeof buf);
    if (n == 0) {
        errno = EMSGSIZE;
        return -1;
    }
    return hil_link_send_bytes(l, buf, n, deadline);
}

/* Serial: take one delimited frame out of the receive buffer, if there is one. */
/* A frame of the version this end speaks; a version 1 session never reads a
 * frame as version 2 (its first byte would only be a mangled magic). */
static HilDecode decode(const HilLink *l, const uint8_t *in, size_t n, HilFrame *f) {
    if (l->rx_version == 1) return hil_decode_keyed(in, n, &l->key, f);
    return hil_decode_any(in, n, &l->key, l->rx_base, f);
}

static int take_delimited(HilLink *l, HilFrame *f, HilDecode *bad, HilRecv *out) {
    for (;;) {
        size_t i = 0;
        while (i < l->rx_len && l->rx[i] != 0) i++;
        if (i == l->rx_len) {
            if (l->rx_len == sizeof l->rx) { /* no delimiter in a full buffer: garbage */
                l->rx_len = 0;
                l->rx_skip = 1;
            }
            return 0;
        }
        uint8_t frame[HIL_MAX_FRAME];
        size_t n = i == 0 ? 0 : hil_cobs_decode(l->rx, i, frame, sizeof frame);
        int skipped = l->rx_skip;
        memmove(l->rx, l->rx + i + 1, l->rx_len - i - 1);
        l->rx_len -= i + 1;
        l->rx_skip = 0;
        if (i == 0 && !skipped) continue; /* two delimiters in a row: no frame */
        *bad = skipped ? HIL_DECODE_LENGTH : n == 0 ? HIL_DECODE_SHORT
                                                   : decode(l, frame, n, f);
        if (*bad == HIL_DECODE_VERSION) l->other_version = frame[2];
        *out = *bad == HIL_DECODE_OK ? HIL_RECV_FRAME : HIL_RECV_BAD;
        return 1;
    }
}

HilRecv hil_link_recv(HilLink *l, HilFrame *f, double deadline, HilDecode *bad) {
    HilRecv out;
    *bad = HIL_DECODE_OK;
    if (l->fd < 0) {
        errno = ENOTCONN;
        return HIL_RECV_ERROR;
    }
    for (;;) {
        if (l->serial && take_delimited(l, f, bad, &out)) return out;
        int rc = wait_fd(l->fd, 0, deadline);
        if (rc < 0) return HIL_RECV_ERROR;
        if (rc == 0) return HIL_RECV_TIMEOUT;
        if (l->serial) {
            ssize_t r = read(l->fd, l->rx + l->rx_len, sizeof l->rx - l->rx_len);
            if (r == 0) {
                errno = EIO; /* readable with nothing to read: the device hung up */
                return HIL_RECV_ERROR;
            }
            if (r < 0) {
                if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
                return HIL_RECV_ERROR;
            }
            l->rx_len += (size_t)r;
            l->wire_bytes += (uint64_t)r;
            continue;
        }
        uint8_t buf[HIL_MAX_FRAME + 1];
        struct sockaddr_storage from;
        socklen_t from_len = sizeof from;
        ssize_t r = recvfrom(l->fd, buf, sizeof buf, 0, (struct sockaddr *)&from, &from_len);
        if (r < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
            return HIL_RECV_ERROR;
        }
        l->wire_bytes += (uint64_t)r;
        *bad = r > (ssize_t)HIL_MAX_FRAME ? HIL_DECODE_LENGTH
                                          : decode(l, buf, (size_t)r, f);
        if (*bad == HIL_DECODE_VERSION) l->other_version = buf[2];
        /* Replies go to the sender of the last valid frame: a bad datagram from
         * elsewhere must not divert them. */
        if (l->server && *bad == HIL_DECODE_OK && from_len <= sizeof l->peer) {
            memcpy(l->peer, &from, from_len);
            l->peer_len = (unsigned)from_len;
        }
        return *bad == HIL_DECODE_OK ? HIL_RECV_FRAME : HIL_RECV_BAD;
    }
}
