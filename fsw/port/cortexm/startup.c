/* Reset and exception vectors for a Cortex-M with the GNU toolchain.
 * Reset: enable the FPU (when the build uses it), copy .data from flash,
 * zero .bss, run main, and report its return value as the exit status.
 * Every fault ends the program with a distinct non-zero status, so an
 * emulator run never hangs on a bad build. */
#include <stdint.h>
#include "port.h"

extern uint32_t __data_load__, __data_start__, __data_end__;
extern uint32_t __bss_start__, __bss_end__;
extern uint32_t __stack_top__;

int main(void);
void Reset_Handler(void) __attribute__((noreturn));

/* System Control Block registers (ARMv7-M ARM, B3.2). */
#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define SCB_CFSR (*(volatile uint32_t *)0xE000ED28u)
#define SCB_SHCSR (*(volatile uint32_t *)0xE000ED24u)
#define SCB_CCR (*(volatile uint32_t *)0xE000ED14u)

enum {
    EXIT_HARDFAULT = 90,
    EXIT_MEMMANAGE = 91,
    EXIT_BUSFAULT = 92,
    EXIT_USAGEFAULT = 93,
    EXIT_UNEXPECTED_IRQ = 94,
    EXIT_MAIN_RETURNED_BAD = 95
};

static void fault_exit(const char *what, int32_t code) __attribute__((noreturn));
static void fault_exit(const char *what, int32_t code)
{
    port_puts(what);
#if defined(__ARM_ARCH_7M__) || defined(__ARM_ARCH_7EM__)
    port_put_kv(" CFSR=", (int32_t)SCB_CFSR);
#else
    port_puts("\n");
#endif
    port_exit(code);
}

static void HardFault_Handler(void) { fault_exit("fault: HardFault", EXIT_HARDFAULT); }
static void MemManage_Handler(void) { fault_exit("fault: MemManage", EXIT_MEMMANAGE); }
static void BusFault_Handler(void) { fault_exit("fault: BusFault", EXIT_BUSFAULT); }
static void UsageFault_Handler(void) { fault_exit("fault: UsageFault (FPU off?)", EXIT_USAGEFAULT); }
static void Default_Handler(void) { fault_exit("fault: unexpected exception", EXIT_UNEXPECTED_IRQ); }

typedef void (*vector_t)(void);

/* 16 system vectors + the 32 external interrupts of the AN386 (UARTs,
 * timers, ...); nothing is enabled, so all of them are trapped. */
#define N_EXT_IRQ 32
__attribute__((section(".vectors"), used)) static const vector_t vectors[16 + N_EXT_IRQ] = {
    (vector_t)(uintptr_t)&__stack_top__, /* initial MSP */
    Reset_Handler,
    Default_Handler,   /* NMI */
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0, 0, 0, 0,        /* reserved */
    Default_Handler,   /* SVCall */
    Default_Handler,   /* DebugMonitor */
    0,                 /* reserved */
    Default_Handler,   /* PendSV */
    Default_Handler,   /* SysTick */
#define D Default_Handler
    D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D,
    D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D
#undef D
};

void Reset_Handler(void)
{
    uint32_t *dst;
    const uint32_t *src;
    int rc;
#if defined(__ARM_FP) && !defined(PORT_NO_FPU_ENABLE)
    /* CP10 and CP11 full access (bits 20-23). Must precede the first FP
     * instruction, which without it is a NOCP UsageFault. PORT_NO_FPU_ENABLE
     * exists only for the negative control of `make test-cross`, which shows
     * that QEMU does trap FP use without it (so the normal run proves this). */
    SCB_CPACR |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
#if defined(__ARM_ARCH_7M__) || defined(__ARM_ARCH_7EM__)
    /* Report usage/bus/memory faults as themselves rather than as HardFault,
     * and trap integer division by zero instead of returning 0. */
    SCB_SHCSR |= (1u << 18) | (1u << 17) | (1u << 16);
    SCB_CCR |= (1u << 4);
#endif
    for (src = &__data_load__, dst = &__data_start__; dst < &__data_end__;) {
        *dst++ = *src++;
    }
    for (dst = &__bss_start__; dst < &__bss_end__;) {
        *dst++ = 0u;
    }
    rc = main();
    port_exit(rc >= 0 ? rc : EXIT_MAIN_RETURNED_BAD);
}
