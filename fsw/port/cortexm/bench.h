/* Benchmark harness for the step functions (bench.elf). Each case is one
 * row of a table: the setup runs uncounted (state init, canned inputs), the
 * run makes exactly one call of the function under test. The emulator
 * (scripts/timing/emu.py) counts executed instructions between the marker
 * calls bench_begin(i) and bench_end(i) around run(); the harness measures
 * stack use itself by painting the stack before the run. */
#ifndef BENCH_H
#define BENCH_H

#include <stdint.h>

typedef struct {
    const char *name;     /* row of the timing table, e.g. "magfilter" */
    const char *func;     /* symbol whose static stack path is reported */
    const char *variant;  /* input set: nominal, fault, saturated, first, ... */
    void (*setup)(void);  /* not counted */
    void (*run)(void);    /* counted: one call of func */
    void (*note)(void);   /* optional, after the run: prints what state the case reached */
} bench_case_t;

extern const bench_case_t bench_cases[];
extern const uint32_t bench_n_cases;

#endif /* BENCH_H */
