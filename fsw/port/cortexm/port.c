/* Semihosting transport for port.h (Arm "Semihosting for AArch32 and
 * AArch64", v2.0): r0 = operation, r1 = parameter, BKPT 0xAB on M-profile. */
#include "port.h"

enum {
    SEMI_SYS_WRITE0 = 0x04,          /* NUL-terminated string to the debug console */
    SEMI_SYS_EXIT = 0x18,
    SEMI_SYS_EXIT_EXTENDED = 0x20,   /* exit with a status code (QEMU >= 5) */
    SEMI_ADP_APPLICATION_EXIT = 0x20026
};

__attribute__((noinline)) int32_t port_semihost(int32_t op, const void *arg)
{
    register int32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void port_puts(const char *s)
{
    (void)port_semihost(SEMI_SYS_WRITE0, s);
}

void port_put_int(int32_t v)
{
    char buf[16];
    char *p = &buf[sizeof buf - 1];
    uint32_t u = (v < 0) ? (uint32_t)0 - (uint32_t)v : (uint32_t)v;
    *p = '\0';
    do {
        *--p = (char)('0' + (u % 10u));
        u /= 10u;
    } while (u != 0u);
    if (v < 0) {
        *--p = '-';
    }
    port_puts(p);
}

void port_put_kv(const char *s, int32_t v)
{
    port_puts(s);
    port_put_int(v);
    port_puts("\n");
}

void port_exit(int32_t code)
{
    /* EXIT_EXTENDED carries the status; plain EXIT only says pass/fail. */
    uint32_t block[2];
    block[0] = SEMI_ADP_APPLICATION_EXIT;
    block[1] = (uint32_t)code;
    (void)port_semihost(SEMI_SYS_EXIT_EXTENDED, block);
    (void)port_semihost(SEMI_SYS_EXIT, (const void *)(uintptr_t)(code == 0 ? SEMI_ADP_APPLICATION_EXIT : 0x20023));
    for (;;) {
        __asm__ volatile("wfi");
    }
}
