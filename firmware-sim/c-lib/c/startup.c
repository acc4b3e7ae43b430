/* Bare-metal start for QEMU's Cortex-M machines: a vector table, .bss zeroed, main(), and
 * semihosting (SYS_WRITE0, SYS_EXIT) for output and the exit status. No C library. */
#include <stdint.h>

#include "semihosting.h"

extern uint32_t _sbss, _ebss, _stack_top;
int main(void);

static int32_t semihost(int32_t op, const void *arg) {
    register int32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sh_puts(const char *s) { (void)semihost(0x04, s); }

void sh_exit(int ok) {
    /* ADP_Stopped_ApplicationExit (exit status 0) or ADP_Stopped_RunTimeErrorUnknown (1). */
    (void)semihost(0x18, (const void *)(uintptr_t)(ok ? 0x20026u : 0x20023u));
    for (;;) {
    }
}

void Reset_Handler(void);
void Reset_Handler(void) {
#if defined(__ARM_FP)
    /* Cortex-M4F: enable the FPU (CP10 and CP11 full access in CPACR) before any float code. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    for (uint32_t *p = &_sbss; p < &_ebss; ++p) {
        *p = 0;
    }
    sh_exit(main() == 0);
}

__attribute__((section(".vectors"), used)) const uintptr_t vector_table[2] = {
    (uintptr_t)&_stack_top,
    (uintptr_t)&Reset_Handler,
};
