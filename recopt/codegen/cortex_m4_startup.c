/* Bare-metal start-up and semihosting for recopt's Cortex-M4F test harness on QEMU's
 * mps2-an386 board (not part of the exported allocator). The vector table sits at 0x0,
 * the reset handler copies .data, clears .bss, paints the stack (so the harness can
 * measure its high-water mark), turns the FPU on and calls main; output and exit go
 * through ARM semihosting (BKPT 0xAB). */
#include <stdint.h>

extern uint32_t __etext, __data_start__, __data_end__, __bss_start__, __bss_end__;
extern uint32_t __stack_limit__, __stack_top__;
int main(void);

#define STACK_PAINT 0xDEADBEEFu

static int semihost(int op, const void *arg) {
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void harness_write(const char *text) { semihost(0x04, text); } /* SYS_WRITE0 */

void harness_exit(int code) {
    /* SYS_EXIT_EXTENDED: ADP_Stopped_ApplicationExit and the exit code */
    uint32_t block[2] = {0x20026u, (uint32_t)code};
    semihost(0x20, block);
    for (;;) {}
}

/* the lowest stack address written since the stack was painted */
uintptr_t harness_deepest(void) {
    const uint32_t *p = &__stack_limit__;
    while (p < &__stack_top__ && *p == STACK_PAINT) ++p;
    return (uintptr_t)p;
}

void harness_paint_stack(void) {
    /* paint from the limit up to a little below the current stack pointer */
    uint32_t *p = &__stack_limit__;
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    while (p < sp - 16) *p++ = STACK_PAINT;
}

void Reset_Handler(void) {
    uint32_t *src = &__etext, *dst = &__data_start__;
    while (dst < &__data_end__) *dst++ = *src++;
    for (dst = &__bss_start__; dst < &__bss_end__; ++dst) *dst = 0;
    /* CPACR: full access to CP10 and CP11, the single-precision FPU */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb");
    harness_exit(main());
}

static void Fault_Handler(void) { harness_write("fault\n"); harness_exit(3); }

__attribute__((section(".vectors"), used))
static void (*const vectors[16])(void) = {
    (void (*)(void))(&__stack_top__), Reset_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, Fault_Handler, Fault_Handler, 0, 0, 0, 0, Fault_Handler, Fault_Handler,
    0, Fault_Handler, Fault_Handler,
};
