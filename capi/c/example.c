/*
 * The C API in twenty lines (docs/c-api.md): load a blob at start-up, tick at
 * 10 Hz. The three functions at the top stand for the ECU's own; the host C
 * test (tests/tests/c_api.rs) compiles and runs this file.
 * SPDX-License-Identifier: MIT OR Apache-2.0
 */
#include "ualfd.h"

static void log_error(const char *what, uint32_t index, int64_t found, int64_t expected) {
  (void)what, (void)index, (void)found, (void)expected;
}
static void send_command(float v_m_s, float w_deg_s) { (void)v_m_s, (void)w_deg_s; }
static void record(uint8_t mode, uint8_t reason, float explained, float unexplained) {
  (void)mode, (void)reason, (void)explained, (void)unexplained;
}

static ualfd_net_t net;         /* 323 KB, 8-byte aligned: the type states both */
static ualfd_controller_t ctrl; /* 2.2 KB */

int ecu_init(const uint8_t *blob, size_t len) { /* e.g. a calibration sector */
  ualfd_error_t e;
  if (ualfd_net_load(&net, blob, len, &e) != UALFD_OK) {
    log_error(ualfd_status_name(e.status), e.index, e.found, e.expected);
    return ualfd_controller_init(&ctrl, NULL, NULL, NULL); /* no network: always safe */
  }
  return ualfd_controller_init(&ctrl, &net, NULL, NULL); /* UALfD gate, blob threshold */
}

void ecu_tick_10hz(const ualfd_frame_t *frame /* NULL: no frame this tick */) {
  ualfd_telemetry_t t;
  ualfd_controller_tick(&ctrl, frame, &t, NULL);
  send_command(t.v_m_s, t.w_deg_s); /* finite in every mode */
  record(t.mode, t.reason, t.explained, t.unexplained);
}
