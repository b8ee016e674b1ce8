/* Linux SocketCAN port (raw CAN socket) for the fsw_node program. */
#ifndef FSW_PORT_SOCKETCAN_H
#define FSW_PORT_SOCKETCAN_H

#include <stddef.h>

#include "fsw_can_port.h"

typedef struct {
    int fd;
    unsigned long rx_errors;   /* read() failures other than "nothing pending" */
    unsigned long tx_full;     /* write() refused: transmit queue full (ENOBUFS/EAGAIN) */
    unsigned long tx_errors;   /* other write() failures */
} fsw_socketcan_t;

/* Opens a raw CAN socket on ifname, non-blocking, with kernel filters that
 * pass only the interface's frames addressed to node_id or broadcast (0);
 * node_id 0 passes every frame of the interface's block. 0 on success; -1
 * and a message naming the cause in err otherwise. */
int fsw_socketcan_open(fsw_socketcan_t *s, const char *ifname, unsigned node_id, char *err, size_t errlen);

/* The port (send/recv) over an open socket. */
fsw_can_port_t fsw_socketcan_port(fsw_socketcan_t *s);

/* Waits until a frame is readable or timeout_ms passes (-1: forever).
 * 1 readable, 0 timeout, -1 interrupted by a signal or failed (errno set). */
int fsw_socketcan_wait(fsw_socketcan_t *s, int timeout_ms);

void fsw_socketcan_close(fsw_socketcan_t *s);

#endif /* FSW_PORT_SOCKETCAN_H */
