/* Bare-metal Cortex-M port: the few services the image and the benchmark
 * harness need from the board. On QEMU (mps2-an386) and under the unicorn
 * counter these go through Arm semihosting (BKPT 0xAB); on a real OBC
 * port_puts would go to a debug UART and port_exit would reset or halt. */
#ifndef PORT_H
#define PORT_H

#include <stdint.h>

/* One semihosting request. Kept out of line on purpose: the unicorn counter
 * (scripts/timing/emu.py) services requests by intercepting this symbol. */
int32_t port_semihost(int32_t op, const void *arg);

void port_puts(const char *s);
/* Writes the decimal value v. */
void port_put_int(int32_t v);
/* Writes s followed by the decimal value v and a newline. */
void port_put_kv(const char *s, int32_t v);
/* Ends the program with exit status code (0 = pass); never returns. */
void port_exit(int32_t code) __attribute__((noreturn));

#endif /* PORT_H */
