/* Vector table and reset code for Cortex-M4F on QEMU mps2-an386. */
#include <stddef.h>
#include <stdint.h>

#include "semihost.h"

/* Linker-script symbols; only their addresses are meaningful. */
extern uint32_t _estack;
extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[];

int main(void);
void Reset_Handler(void);
void Fault_Handler(void);
void reset_c(void);

/* Naked and pure asm: the FPU must be on before the compiler may emit any
   VFP instruction (e.g. a vpush or a vmov in an optimised copy loop). */
__attribute__((naked)) void Reset_Handler(void)
{
    __asm__ volatile(
        "ldr r0, =0xE000ED88\n"      /* CPACR */
        "ldr r1, [r0]\n"
        "orr r1, r1, #(0xF << 20)\n" /* CP10, CP11: full access */
        "str r1, [r0]\n"
        "dsb\n"
        "isb\n"
        "b reset_c\n"
        ".ltorg\n");
}

/* Word counts via integer addresses: the symbols are distinct objects to C. */
static size_t words(const uint32_t *begin, const uint32_t *end)
{
    return ((uintptr_t)end - (uintptr_t)begin) / sizeof(uint32_t);
}

void reset_c(void)
{
    size_t i;
    size_t ndata = words(_sdata, _edata);
    size_t nbss = words(_sbss, _ebss);

    for (i = 0; i < ndata; ++i) {
        _sdata[i] = _sidata[i];
    }
    for (i = 0; i < nbss; ++i) {
        _sbss[i] = 0u;
    }
    sh_exit(main() == 0);
}

void Fault_Handler(void)
{
    sh_write0("FAULT\n");
    sh_exit(0);
}

typedef void (*vector_fn)(void);

/* Entry 0 is the initial SP; 1 reset; 2-6 NMI, HardFault, MemManage, BusFault, UsageFault;
   11 SVCall, 12 DebugMon, 14 PendSV, 15 SysTick. None of those is expected here. */
__attribute__((section(".vectors"), used)) static const vector_fn vectors[16] = {
    (vector_fn)(uintptr_t)&_estack,
    Reset_Handler,
    Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler,
    0, 0, 0, 0,
    Fault_Handler, Fault_Handler, 0, Fault_Handler, Fault_Handler,
};
