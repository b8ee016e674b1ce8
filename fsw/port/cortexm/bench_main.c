/* Runs every benchmark case once, in table order, between the markers the
 * instruction counters look for, and prints one line per case:
 *   bench <index> <name> <func> <variant> stack <bytes>
 * and, for cases with a note function, "note <index> <text>" after it.
 * The stack figure is the high-water mark below the caller's SP during
 * run(), from painting the free stack with a pattern first. */
#include <stdint.h>
#include "bench.h"
#include "port.h"

extern uint32_t __stack_limit__;

#define PAINT 0xC5C5C5C5u

/* Written by bench_begin: the SP at which run() is called. */
static volatile uint32_t run_sp;

static inline uint32_t read_sp(void)
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

/* Leaf without a frame, so everything below the caller's SP gets painted. */
__attribute__((noinline)) static void paint_stack(void)
{
    volatile uint32_t *p = &__stack_limit__;
    volatile uint32_t *end = (volatile uint32_t *)(uintptr_t)read_sp();
    while (p < end) {
        *p++ = PAINT;
    }
}

/* Markers: the counters count instructions executed after the first
 * instruction of bench_begin and before the first of bench_end. */
__attribute__((noinline)) void bench_begin(uint32_t index)
{
    run_sp = read_sp();
    __asm__ volatile("" ::"r"(index) : "memory");
}

__attribute__((noinline)) void bench_end(uint32_t index)
{
    __asm__ volatile("" ::"r"(index) : "memory");
}

static uint32_t stack_used(int *overflow)
{
    const uint32_t *p = &__stack_limit__;
    const uint32_t *top = (const uint32_t *)(uintptr_t)run_sp;
    *overflow = (*p != PAINT);
    while (p < top && *p == PAINT) {
        ++p;
    }
    return (uint32_t)((uintptr_t)top - (uintptr_t)p);
}

static void put_word(const char *w)
{
    port_puts(" ");
    port_puts(w[0] != '\0' ? w : "-");
}

int main(void)
{
    uint32_t i;
    int overflow = 0;
    int any_overflow = 0;
    port_put_kv("bench cases ", (int32_t)bench_n_cases);
    for (i = 0; i < bench_n_cases; ++i) {
        const bench_case_t *c = &bench_cases[i];
        uint32_t used;
        c->setup();
        paint_stack();
        bench_begin(i);
        c->run();
        bench_end(i);
        used = stack_used(&overflow);
        any_overflow |= overflow;
        port_puts("bench ");
        port_put_int((int32_t)i);
        put_word(c->name);
        put_word(c->func);
        put_word(c->variant);
        put_word(overflow ? "stack-overflow" : "stack");
        port_put_kv(" ", (int32_t)used);
        if (c->note != 0) {
            port_puts("note ");
            port_put_int((int32_t)i);
            c->note();
        }
    }
    port_puts("bench done\n");
    return any_overflow ? 1 : 0;
}
