/* What fsw_node prints on stdout for the harness that started it (sil/vcan.py reads these
 * through sil/_fsw_abi.py, generated from this file by fsw/abi/gen.py):
 *
 *   FSW_NODE_LINE_READY " node=N can=IFACE mode=lockstep|free-run dt_s=X"   once the socket is bound
 *   FSW_NODE_LINE_EXIT " SIGTERM|SIGINT"                                    on the way out, then
 *   FSW_NODE_LINE_COUNTERS " node=N key=value ..."                          the node's counters */
#ifndef FSW_NODE_PROTOCOL_H
#define FSW_NODE_PROTOCOL_H

#define FSW_NODE_LINE_READY "fsw_node: ready"
#define FSW_NODE_LINE_EXIT "fsw_node: exit on"
#define FSW_NODE_LINE_COUNTERS "fsw_node: counters"

#endif
