/* fsw_node: one satellite's flight software as a Linux process on SocketCAN.
 *
 *   fsw_node --can IFACE --node N --config FILE [--lockstep | --free-run]
 *
 * --lockstep (default): one flight cycle per TICK frame from the harness.
 * --free-run: one cycle every dt_s (from the config) on CLOCK_MONOTONIC, with
 *   the sensor frames received since the previous cycle.
 * Prints "fsw_node: ready ..." once the socket is bound (the harness waits for
 * it; the lines are fsw_node_protocol.h's), exits 0 on SIGTERM/SIGINT after printing its counters, 2 on a usage or
 * configuration error, 1 when the CAN socket fails. */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config_file.h"
#include "fsw_node.h"
#include "fsw_node_protocol.h"
#include "socketcan.h"

#define POLL_MS_LOCKSTEP 250   /* upper bound on the reaction time to SIGTERM */
#define FRAMES_PER_POLL 64u

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    g_stop = sig;
}

static void usage(FILE *to)
{
    fprintf(to,
            "usage: fsw_node --can IFACE --node N --config FILE [--lockstep | --free-run]\n"
            "  --can IFACE     SocketCAN interface (e.g. vcan0)\n"
            "  --node N        this satellite's node id (1 or 2; also its CAN node id)\n"
            "  --config FILE   'key = value' lines for fsw_cycle_config_set ('#' comments)\n"
            "  --lockstep      one cycle per TICK frame (default)\n"
            "  --free-run      one cycle every dt_s on the monotonic clock\n");
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void print_counters(const fsw_node_t *n, const fsw_socketcan_t *s, unsigned long overruns)
{
    uint32_t i;
    printf(FSW_NODE_LINE_COUNTERS " node=%u", (unsigned)n->node_id);
    for (i = 0; i < FSW_NODE_N_COUNTERS; ++i) {
        printf(" %s=%lu", fsw_node_counter_name(i), (unsigned long)fsw_node_counter_value(&n->counters, i));
    }
    printf(" sock_rx_errors=%lu sock_tx_full=%lu sock_tx_errors=%lu overruns=%lu\n", s->rx_errors, s->tx_full,
           s->tx_errors, overruns);
    fflush(stdout);
}

/* Waits up to ms for frames and handles what came. False on a poll error
 * (reported, the counters printed, the socket closed): the caller exits 1. */
static bool wait_and_poll(fsw_node_t *n, fsw_socketcan_t *s, int ms, const char *iface, unsigned long overruns)
{
    const int r = fsw_socketcan_wait(s, ms);
    if (r > 0) {
        (void)fsw_node_poll(n, FRAMES_PER_POLL);
    } else if (r < 0 && errno != EINTR) {
        fprintf(stderr, "fsw_node: error: poll on %s: %s\n", iface, strerror(errno));
        print_counters(n, s, overruns);
        fsw_socketcan_close(s);
        return false;
    }
    return true;
}

static int parse_node(const char *s, unsigned *out)
{
    char *end;
    long v;
    errno = 0;
    v = strtol(s, &end, 10);
    if (*s == '\0' || *end != '\0' || errno != 0 || v < 1 || v > (long)FSW_CAN_NODE_MAX) {
        return -1;
    }
    *out = (unsigned)v;
    return 0;
}

int main(int argc, char **argv)
{
    const char *iface = NULL, *config = NULL;
    unsigned node_id = 0;
    int free_run = 0, i;
    static fsw_cycle_config_t cfg;   /* large structs off the stack */
    static fsw_node_t node;
    fsw_socketcan_t sock;
    fsw_can_port_t port;
    char err[512];
    struct sigaction sa;
    unsigned long overruns = 0;
    fsw_status_t st;

    setvbuf(stdout, NULL, _IOLBF, 0);
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        if (strcmp(a, "--can") == 0 && i + 1 < argc) {
            iface = argv[++i];
        } else if (strcmp(a, "--node") == 0 && i + 1 < argc) {
            if (parse_node(argv[++i], &node_id) != 0) {
                fprintf(stderr, "fsw_node: error: --node must be an integer 1..%u, got '%s'\n",
                        (unsigned)FSW_CAN_NODE_MAX, argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--config") == 0 && i + 1 < argc) {
            config = argv[++i];
        } else if (strcmp(a, "--lockstep") == 0) {
            free_run = 0;
        } else if (strcmp(a, "--free-run") == 0) {
            free_run = 1;
        } else if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "fsw_node: error: unknown or incomplete argument '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (iface == NULL || node_id == 0 || config == NULL) {
        fprintf(stderr, "fsw_node: error: --can, --node and --config are required\n");
        usage(stderr);
        return 2;
    }
    if (fsw_app_load_config(config, node_id, &cfg, err, sizeof(err)) != 0) {
        fprintf(stderr, "fsw_node: error: %s\n", err);
        return 2;
    }
    if (fsw_socketcan_open(&sock, iface, node_id, err, sizeof(err)) != 0) {
        fprintf(stderr, "fsw_node: error: %s\n", err);
        return 1;
    }
    port = fsw_socketcan_port(&sock);
    st = fsw_node_init(&node, (uint8_t)node_id, free_run ? FSW_NODE_FREE_RUN : FSW_NODE_LOCKSTEP, &cfg, &port);
    if (st != FSW_OK) {
        fprintf(stderr, "fsw_node: error: %s: fsw_node_init failed (status %d): the configuration fails "
                "fsw_cycle_init's cross-parameter checks\n", config, (int)st);
        fsw_socketcan_close(&sock);
        return 2;
    }

    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;   /* no SA_RESTART: poll() returns EINTR at once */
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);

    printf(FSW_NODE_LINE_READY " node=%u can=%s mode=%s dt_s=%.9g\n", node_id, iface, free_run ? "free-run" : "lockstep",
           (double)cfg.dt_s);

    if (!free_run) {
        while (!g_stop) {
            if (!wait_and_poll(&node, &sock, POLL_MS_LOCKSTEP, iface, overruns)) {
                return 1;
            }
        }
    } else {
        const double dt = (double)cfg.dt_s;
        const fsw_time_ms_t period_ms = node.cycle.period_ms;
        const double t0 = now_s();
        fsw_time_ms_t k = 0;
        double next = t0 + dt;
        while (!g_stop) {
            double now = now_s();
            if (now >= next) {
                /* The cycle takes what arrived up to its deadline, bounded: a node
                 * babbling on the bus must not hold the cycle back (the rest is
                 * read after it). Mission time is the schedule (k periods, in
                 * integer ms), not the jittery wake-up time. */
                (void)fsw_node_free_run_step(&node, k * period_ms, FSW_NODE_FREE_RUN_POLL_MAX);
                k++;
                next += dt;
                if (now_s() > next) {
                    overruns++;               /* a late cycle: restart the schedule, never catch up in a burst */
                    next = now_s() + dt;
                }
                continue;
            }
            if (!wait_and_poll(&node, &sock, (int)((next - now) * 1000.0) + 1, iface, overruns)) {
                return 1;
            }
        }
    }
    printf(FSW_NODE_LINE_EXIT " %s\n", g_stop == SIGTERM ? "SIGTERM" : "SIGINT");
    print_counters(&node, &sock, overruns);
    fsw_socketcan_close(&sock);
    return 0;
}
