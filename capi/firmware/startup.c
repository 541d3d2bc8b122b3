/*
 * Start-up of the C firmware on a bare Cortex-M4: the vector table, the
 * reset handler (FPU on for the hard-float build, .data copied, .bss
 * zeroed) and semihosting (console output and exit status under QEMU).
 * SPDX-License-Identifier: MIT OR Apache-2.0
 */
#include <stdint.h>

#include "firmware.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

/* Semihosting call `op` with argument `arg` (QEMU's -semihosting). */
static int semihost(int op, const void *arg) {
  register int r0 __asm__("r0") = op;
  register const void *r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void firmware_print(const char *s) { semihost(0x04, s); /* SYS_WRITE0 */ }

void firmware_exit(int ok) {
  /* SYS_EXIT: ADP_Stopped_ApplicationExit (QEMU exits 0) or
   * ADP_Stopped_RunTimeErrorUnknown (QEMU exits 1). */
  semihost(0x18, (const void *)(uintptr_t)(ok ? 0x20026u : 0x20023u));
  for (;;) {
  }
}

void reset_handler(void) {
#if defined(__ARM_FP)
  /* CPACR: full access to CP10 and CP11 (the FPU) before any float. */
  *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
  __asm__ volatile("dsb\n isb" ::: "memory");
#endif
  for (uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;) {
    *d++ = *s++;
  }
  for (uint32_t *d = &_sbss; d < &_ebss;) {
    *d++ = 0;
  }
  firmware_exit(main() == 0);
}

static void fault_handler(void) {
  firmware_print("fault: the C firmware took an exception\n");
  firmware_exit(0);
}

__attribute__((section(".vectors"), used)) static const void *const vectors[16] = {
    &_estack,      (const void *)reset_handler, (const void *)fault_handler, (const void *)fault_handler,
    (const void *)fault_handler, (const void *)fault_handler, (const void *)fault_handler, 0,
    0,             0,                           0,                           (const void *)fault_handler,
    (const void *)fault_handler, 0,             (const void *)fault_handler, (const void *)fault_handler,
};
