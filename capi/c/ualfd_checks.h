/*
 * The C API's checks, shared by the host C test (tests/build.rs compiles it
 * with the host's cc) and the Cortex-M C firmware (capi/firmware): the
 * golden vectors and the recorded drive bit for bit, and the error codes.
 * SPDX-License-Identifier: MIT OR Apache-2.0
 */
#ifndef UALFD_CHECKS_H
#define UALFD_CHECKS_H

#include <stddef.h>
#include <stdint.h>

#include "ualfd.h"

/* The blobs the checks load (bytes and length of each). */
typedef struct {
  const uint8_t *paper_f32;
  size_t paper_f32_len;
  const uint8_t *paper_fixed;
  size_t paper_fixed_len;
  const uint8_t *drive_f32;
  size_t drive_f32_len;
  const uint8_t *drive_fixed;
  size_t drive_fixed_len;
  const uint8_t *density_f32;
  size_t density_f32_len;
  const uint8_t *density_fixed;
  size_t density_fixed_len;
  /* paper_f32 and paper_fixed signed with the test key (ualfd_vectors.h). */
  const uint8_t *signed_f32;
  size_t signed_f32_len;
  const uint8_t *signed_fixed;
  size_t signed_fixed_len;
} ualfd_check_blobs_t;

/* The platform's output: writes a NUL-terminated string. The platform
 * passes it in, so the checks call nothing of the platform's by name. */
typedef void (*ualfd_check_print_t)(const char *s);

/* Prints an unsigned number in decimal through print. */
void ualfd_check_print_u32(ualfd_check_print_t print, uint32_t v);

/* Runs every check; prints one line per group and each mismatch through
 * print. Returns the number of failed checks (0: all passed). Leaves the
 * golden networks loaded in ualfd_check_net and ualfd_check_qnet. */
uint32_t ualfd_check_all(const ualfd_check_blobs_t *blobs, ualfd_check_print_t print);

/* The networks the checks load (static storage: 323 KB and 165 KB). */
extern ualfd_net_t ualfd_check_net;
extern ualfd_qnet_t ualfd_check_qnet;
extern ualfd_density_t ualfd_check_density;
extern ualfd_qdensity_t ualfd_check_qdensity;

#endif /* UALFD_CHECKS_H */
