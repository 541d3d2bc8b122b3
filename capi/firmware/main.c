/*
 * The C firmware: a C program on a bare Cortex-M4 (QEMU mps2-an386, hard-
 * and soft-float builds) linked against libualfd_capi.a through ualfd.h. It runs
 * the C API's checks (capi/c/ualfd_checks.c: golden vectors, the recorded
 * drive, error paths) and reports the C calls' instructions (SysTick, exact
 * under -icount shift=0) and stack (painting), in the lines run.sh compares
 * with the Rust firmware's (qemu-cortex-m). Exits non-zero on any mismatch.
 * SPDX-License-Identifier: MIT OR Apache-2.0
 */
#include <stdint.h>

#include "firmware.h"
#include "ualfd.h"
#include "ualfd_checks.h"
#include "ualfd_vectors.h"

extern const uint8_t blob_paper_f32[], blob_paper_fixed[], blob_drive_f32[], blob_drive_fixed[], blob_density_f32[],
    blob_density_fixed[], blob_signed_f32[], blob_signed_fixed[];
extern const uint32_t blob_paper_f32_len, blob_paper_fixed_len, blob_drive_f32_len, blob_drive_fixed_len,
    blob_density_f32_len, blob_density_fixed_len, blob_signed_f32_len, blob_signed_fixed_len;

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
/* With -icount shift=0 QEMU runs one instruction per ns and the an386's
 * 25 MHz SysTick counts once per 40 instructions. */
#define INSTRUCTIONS_PER_TICK 40u

/* Stack bytes painted for the stack figures, and left alone right below the
 * measuring function's stack pointer. */
#define PAINT_BYTES (32u * 1024u)
#define GUARD_BYTES 256u
#define PATTERN 0xDEADBEEFu

static float x_f32[UALFD_INPUTS];
static int32_t x_fixed[UALFD_INPUTS];

static void inputs_of_case(uint32_t i) {
  for (int j = 0; j < UALFD_INPUTS; j++) {
    union {
      uint32_t u;
      float f;
    } v;
    v.u = golden_f32_input[i][j];
    x_f32[j] = v.f;
    x_fixed[j] = (int32_t)golden_fixed_input[i][j];
  }
}

/* One C API call each, their outputs on this frame's stack. */
static void __attribute__((noinline)) evaluate_f32(void) {
  ualfd_prediction_t p;
  ualfd_evaluate(&ualfd_check_net, x_f32, &p, 0);
  __asm__ volatile("" : : "r"(&p) : "memory");
}

static void __attribute__((noinline)) evaluate_fixed(void) {
  ualfd_qprediction_t p;
  ualfd_qevaluate(&ualfd_check_qnet, x_fixed, &p, 0);
  __asm__ volatile("" : : "r"(&p) : "memory");
}

/* One controller tick each on the first frame of the recorded drive, on
 * controllers that have seen the frame before it (so the plausibility
 * comparison runs). */
static ualfd_controller_t tick_ctrl;
static ualfd_qcontroller_t tick_qctrl;
static ualfd_frame_t tick_frame;
static ualfd_qframe_t tick_qframe;

static void __attribute__((noinline)) tick_f32(void) {
  ualfd_telemetry_t t;
  ualfd_controller_tick(&tick_ctrl, &tick_frame, &t, 0);
  __asm__ volatile("" : : "r"(&t) : "memory");
}

static void __attribute__((noinline)) tick_integer(void) {
  ualfd_qtelemetry_t t;
  ualfd_qcontroller_tick(&tick_qctrl, &tick_qframe, &t, 0);
  __asm__ volatile("" : : "r"(&t) : "memory");
}

/* Fresh controllers on the golden networks (with the shipped densities
 * when `density`), primed with `tick_frame` one tick (counter) earlier. */
static void prime(int density) {
  if (density) {
    ualfd_controller_init_density(&tick_ctrl, &ualfd_check_net, &ualfd_check_density, 0, 0);
    ualfd_qcontroller_init_density(&tick_qctrl, &ualfd_check_qnet, &ualfd_check_qdensity, 0, 0);
  } else {
    ualfd_controller_init(&tick_ctrl, &ualfd_check_net, 0, 0);
    ualfd_qcontroller_init(&tick_qctrl, &ualfd_check_qnet, 0, 0);
  }
  ualfd_frame_t before = tick_frame;
  before.counter = (uint8_t)(tick_frame.counter - 1u);
  ualfd_qframe_t qbefore = tick_qframe;
  qbefore.counter = before.counter;
  ualfd_telemetry_t t;
  ualfd_qtelemetry_t q;
  ualfd_controller_tick(&tick_ctrl, &before, &t, 0);
  ualfd_qcontroller_tick(&tick_qctrl, &qbefore, &q, 0);
}

static void prime_ticks(void) { prime(0); }

static void prime_density_ticks(void) { prime(1); }

/* Signed loads of the golden networks (the test key, minimum version 0). */
static ualfd_status_t signed_status;
static void __attribute__((noinline)) load_signed_f32(void) {
  signed_status = ualfd_net_load_signed(&ualfd_check_net, blob_signed_f32, blob_signed_f32_len, test_public_key, 0, 0, 0);
}
static void __attribute__((noinline)) load_signed_fixed(void) {
  signed_status =
      ualfd_qnet_load_signed(&ualfd_check_qnet, blob_signed_fixed, blob_signed_fixed_len, test_public_key, 0, 0, 0);
}
static void __attribute__((noinline)) load_fixed(void) {
  signed_status = ualfd_qnet_load(&ualfd_check_qnet, blob_paper_fixed, blob_paper_fixed_len, 0);
}

static uint32_t instructions(void (*f)(void)) {
  SYST_CVR = 0;
  uint32_t start = SYST_CVR;
  f();
  uint32_t end = SYST_CVR;
  return ((start - end) & 0x00FFFFFFu) * INSTRUCTIONS_PER_TICK;
}

static uint32_t __attribute__((noinline)) stack_bytes(void (*f)(void)) {
  uint32_t sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  volatile uint32_t *top = (volatile uint32_t *)(sp - GUARD_BYTES);
  volatile uint32_t *bottom = (volatile uint32_t *)(sp - PAINT_BYTES);
  for (volatile uint32_t *p = bottom; p < top; p++) {
    *p = PATTERN;
  }
  f();
  volatile uint32_t *p = bottom;
  while (p < top && *p == PATTERN) {
    p++;
  }
  return sp - (uint32_t)(uintptr_t)p;
}

/* Median of n counts (sorted in place). */
static uint32_t median(uint32_t *c, uint32_t n) {
  for (uint32_t i = 1; i < n; i++) {
    for (uint32_t j = i; j > 0 && c[j - 1] > c[j]; j--) {
      uint32_t t = c[j];
      c[j] = c[j - 1];
      c[j - 1] = t;
    }
  }
  return c[n / 2];
}

static void figure(const char *label, uint32_t value, const char *unit) {
  firmware_print(label);
  ualfd_check_print_u32(firmware_print, value);
  firmware_print(unit);
}

int main(void) {
  SYST_RVR = 0x00FFFFFFu;
  SYST_CVR = 0;
  SYST_CSR = 5u; /* enable, core clock */
#if defined(__ARM_FP)
  firmware_print("target: C firmware, thumbv7em-none-eabihf (FPU)\n");
#else
  firmware_print("target: C firmware, thumbv7em-none-eabi (soft-float)\n");
#endif
  const ualfd_check_blobs_t blobs = {blob_paper_f32,     blob_paper_f32_len,     blob_paper_fixed,
                                     blob_paper_fixed_len, blob_drive_f32,        blob_drive_f32_len,
                                     blob_drive_fixed,   blob_drive_fixed_len,   blob_density_f32,
                                     blob_density_f32_len, blob_density_fixed, blob_density_fixed_len,
                                     blob_signed_f32,    blob_signed_f32_len,    blob_signed_fixed,
                                     blob_signed_fixed_len};
  uint32_t failures = ualfd_check_all(&blobs, firmware_print);

  /* Instructions of one call, median over the golden inputs (the f32 ones
   * with an output, as qemu-cortex-m counts them). */
  static uint32_t counts[GOLDEN_F32_CASES + GOLDEN_FIXED_CASES];
  uint32_t n = 0;
  for (uint32_t i = 0; i < GOLDEN_F32_CASES && i < GOLDEN_FIXED_CASES; i++) {
    if (golden_f32_has_output[i]) {
      inputs_of_case(i);
      counts[n++] = instructions(evaluate_f32);
    }
  }
  figure("c evaluate: median ", median(counts, n), " instructions\n");
  for (uint32_t i = 0; i < GOLDEN_FIXED_CASES; i++) {
    inputs_of_case(i);
    counts[i] = instructions(evaluate_fixed);
  }
  figure("c qevaluate: median ", median(counts, GOLDEN_FIXED_CASES), " instructions\n");
  inputs_of_case(0);
  figure("c evaluate stack: ", stack_bytes(evaluate_f32), " bytes\n");
  figure("c qevaluate stack: ", stack_bytes(evaluate_fixed), " bytes\n");

  /* Loading signed blobs: verification (SHA-512 over the whole container,
   * then Ed25519) plus the load itself; the unsigned load for comparison. */
  figure("c net_load_signed (f32): ", instructions(load_signed_f32), " instructions");
  failures += signed_status != UALFD_OK;
  figure(", stack ", stack_bytes(load_signed_f32), " bytes\n");
  figure("c qnet_load_signed (fixed point): ", instructions(load_signed_fixed), " instructions");
  failures += signed_status != UALFD_OK;
  figure(", stack ", stack_bytes(load_signed_fixed), " bytes\n");
  figure("c qnet_load (fixed point, unsigned): ", instructions(load_fixed), " instructions\n");
  failures += signed_status != UALFD_OK;

  /* One tick of each controller (informative: the tick's own WCET is
   * qemu-cortex-m's). */
  tick_frame = (ualfd_frame_t){{60, 40, 60}, {60, 30, 60}, 0.2f, 1.0f, 25, 25, 25, 1, 1, 7};
  ualfd_qframe_from_frame(&tick_frame, &tick_qframe, 0);
  prime_ticks();
  figure("c controller tick: ", instructions(tick_f32), " instructions");
  prime_ticks();
  figure(", stack ", stack_bytes(tick_f32), " bytes\n");
  prime_ticks();
  figure("c integer tick: ", instructions(tick_integer), " instructions");
  prime_ticks();
  figure(", stack ", stack_bytes(tick_integer), " bytes\n");
  /* The same ticks gated by the shipped feature density (the checks loaded
   * it; its cost is the network's pass plus the density's). */
  prime_density_ticks();
  figure("c controller tick with the feature density: ", instructions(tick_f32), " instructions");
  prime_density_ticks();
  figure(", stack ", stack_bytes(tick_f32), " bytes\n");
  prime_density_ticks();
  figure("c integer tick with the integer feature density: ", instructions(tick_integer), " instructions");
  prime_density_ticks();
  figure(", stack ", stack_bytes(tick_integer), " bytes\n");

  firmware_print(failures == 0 ? "c firmware: PASS\n" : "c firmware: FAIL\n");
  return failures == 0 ? 0 : 1;
}
