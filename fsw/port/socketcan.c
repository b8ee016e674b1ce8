/* Linux SocketCAN port: a raw CAN socket behind fsw_can_port_t. */
#include "socketcan.h"

#include <errno.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

static fsw_status_t sc_send(void *ctx, const fsw_can_frame_t *f)
{
    fsw_socketcan_t *s = (fsw_socketcan_t *)ctx;
    struct can_frame cf;
    ssize_t n;
    memset(&cf, 0, sizeof(cf));
    cf.can_id = (f->flags & FSW_CAN_FRAME_EXT) ? ((f->id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f->id & CAN_SFF_MASK);
    if (f->flags & FSW_CAN_FRAME_RTR) {
        cf.can_id |= CAN_RTR_FLAG;
    }
    cf.can_dlc = (f->dlc > 8u) ? 8u : f->dlc;
    memcpy(cf.data, f->data, 8);
    n = write(s->fd, &cf, sizeof(cf));
    if (n == (ssize_t)sizeof(cf)) {
        return FSW_OK;
    }
    if (n < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK)) {
        s->tx_full++;
        return FSW_ERR_NOT_READY;
    }
    s->tx_errors++;
    return FSW_ERR_INPUT;
}

static fsw_status_t sc_recv(void *ctx, fsw_can_frame_t *f)
{
    fsw_socketcan_t *s = (fsw_socketcan_t *)ctx;
    struct can_frame cf;
    ssize_t n = read(s->fd, &cf, sizeof(cf));
    if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
            s->rx_errors++;
            return FSW_ERR_INPUT;
        }
        return FSW_ERR_NOT_READY;
    }
    if (n != (ssize_t)sizeof(cf)) {
        s->rx_errors++;
        return FSW_ERR_NOT_READY;
    }
    memset(f, 0, sizeof(*f));
    f->flags = 0u;
    if (cf.can_id & CAN_EFF_FLAG) {
        f->flags |= FSW_CAN_FRAME_EXT;
        f->id = cf.can_id & CAN_EFF_MASK;
    } else {
        f->id = cf.can_id & CAN_SFF_MASK;
    }
    if (cf.can_id & CAN_RTR_FLAG) {
        f->flags |= FSW_CAN_FRAME_RTR;
    }
    if (cf.can_id & CAN_ERR_FLAG) {
        f->flags |= FSW_CAN_FRAME_ERR;
    }
    f->dlc = cf.can_dlc;
    memcpy(f->data, cf.data, 8);
    return FSW_OK;
}

int fsw_socketcan_open(fsw_socketcan_t *s, const char *ifname, unsigned node_id, char *err, size_t errlen)
{
    struct sockaddr_can addr;
    struct ifreq ifr;
    struct can_filter flt[2];
    socklen_t nflt;
    int fd;

    memset(s, 0, sizeof(*s));
    s->fd = -1;
    if (ifname == NULL || strlen(ifname) >= IFNAMSIZ || ifname[0] == '\0') {
        snprintf(err, errlen, "CAN interface name '%s' is empty or longer than %d characters",
                 ifname ? ifname : "", IFNAMSIZ - 1);
        return -1;
    }
    fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        snprintf(err, errlen, "socket(PF_CAN, SOCK_RAW, CAN_RAW): %s%s", strerror(errno),
                 errno == EAFNOSUPPORT ? " (this kernel has no SocketCAN: use scripts/vm/run.sh)" : "");
        return -1;
    }
    memset(&ifr, 0, sizeof(ifr));
    memcpy(ifr.ifr_name, ifname, strlen(ifname));
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        snprintf(err, errlen, "CAN interface '%s': %s (create it: ip link add dev %s type vcan && "
                 "ip link set up %s)", ifname, strerror(errno), ifname, ifname);
        close(fd);
        return -1;
    }
    /* Only our block, 29-bit ids, addressed to us or broadcast: the kernel
     * drops the other satellite's traffic before it costs a wakeup. */
    flt[0].can_id = (canid_t)(FSW_CAN_ID_BLOCK | node_id) | CAN_EFF_FLAG;
    flt[0].can_mask = (canid_t)(FSW_CAN_ID_BLOCK_MASK | FSW_CAN_ID_NODE_MASK) | CAN_EFF_FLAG;
    flt[1].can_id = (canid_t)(FSW_CAN_ID_BLOCK | FSW_CAN_NODE_BROADCAST) | CAN_EFF_FLAG;
    flt[1].can_mask = flt[0].can_mask;
    nflt = 2;
    if (node_id == 0u) {
        flt[0].can_mask = (canid_t)FSW_CAN_ID_BLOCK_MASK | CAN_EFF_FLAG;
        nflt = 1;
    }
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, flt, (socklen_t)(nflt * sizeof(flt[0]))) < 0) {
        snprintf(err, errlen, "setsockopt(CAN_RAW_FILTER): %s", strerror(errno));
        close(fd);
        return -1;
    }
    memset(&addr, 0, sizeof(addr));
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
        snprintf(err, errlen, "bind to CAN interface '%s': %s", ifname, strerror(errno));
        close(fd);
        return -1;
    }
    s->fd = fd;
    return 0;
}

fsw_can_port_t fsw_socketcan_port(fsw_socketcan_t *s)
{
    fsw_can_port_t p;
    p.ctx = s;
    p.send = sc_send;
    p.recv = sc_recv;
    return p;
}

int fsw_socketcan_wait(fsw_socketcan_t *s, int timeout_ms)
{
    struct pollfd pfd;
    int r;
    pfd.fd = s->fd;
    pfd.events = POLLIN;
    pfd.revents = 0;
    r = poll(&pfd, 1, timeout_ms);
    if (r < 0) {
        return -1;
    }
    return (r > 0) ? 1 : 0;
}

void fsw_socketcan_close(fsw_socketcan_t *s)
{
    if (s->fd >= 0) {
        close(s->fd);
        s->fd = -1;
    }
}
