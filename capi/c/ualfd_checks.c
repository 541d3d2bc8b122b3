/*
 * The C API's checks (see ualfd_checks.h). Freestanding C99: no libc call,
 * so the same file runs on the host and on a bare Cortex-M.
 * SPDX-License-Identifier: MIT OR Apache-2.0
 */
#include "ualfd_checks.h"

#include "ualfd_vectors.h"

ualfd_net_t ualfd_check_net;
ualfd_qnet_t ualfd_check_qnet;

/* A never-loaded network, a controller never initialised, and a copy of
 * the fixed-point blob to corrupt. */
static ualfd_net_t empty_net;
static ualfd_controller_t empty_ctrl;
static ualfd_controller_t ctrl;
static ualfd_qcontroller_t qctrl;
static uint8_t corrupt[200 * 1024];
ualfd_density_t ualfd_check_density;
ualfd_qdensity_t ualfd_check_qdensity;

static uint32_t failures;

/* The platform's output, set by ualfd_check_all. */
static ualfd_check_print_t say;

void ualfd_check_print_u32(ualfd_check_print_t print, uint32_t v) {
  char buf[11];
  int i = 10;
  buf[i] = 0;
  do {
    buf[--i] = (char)('0' + v % 10);
    v /= 10;
  } while (v != 0);
  print(&buf[i]);
}

static void fail(const char *what, uint32_t index) {
  failures++;
  say("MISMATCH ");
  say(what);
  say(" ");
  ualfd_check_print_u32(say, index);
  say("\n");
}

static void expect(int ok, const char *what) {
  if (!ok) {
    fail(what, 0);
  }
}

static uint32_t bits(float f) {
  union {
    float f;
    uint32_t u;
  } x;
  x.f = f;
  return x.u;
}

static float real(uint32_t u) {
  union {
    float f;
    uint32_t u;
  } x;
  x.u = u;
  return x.f;
}

/* 1 if the n bytes at p are all zero. */
static int all_zero(const void *p, size_t n) {
  const uint8_t *b = (const uint8_t *)p;
  for (size_t i = 0; i < n; i++) {
    if (b[i] != 0) {
      return 0;
    }
  }
  return 1;
}

/* 1 if `ok`, else the mismatch of `what` number `index` reported, and 0. */
static uint32_t tally(int ok, const char *what, uint32_t index) {
  if (!ok) {
    fail(what, index);
  }
  return ok ? 1u : 0u;
}

static void summary(const char *what, uint32_t good, uint32_t all) {
  say(what);
  say(": ");
  ualfd_check_print_u32(say, good);
  say("/");
  ualfd_check_print_u32(say, all);
  say(" bit-exact through the C API\n");
}

/* The prediction's golden words, in the golden file's order. */
static void prediction_words(const ualfd_prediction_t *p, uint32_t w[56]) {
  for (int k = 0; k < UALFD_MIXTURES; k++) {
    w[k] = bits(p->weights[k]);
    for (int d = 0; d < UALFD_OUTPUTS; d++) {
      w[10 + 2 * k + d] = bits(p->means[k][d]);
      w[30 + 2 * k + d] = bits(p->variances[k][d]);
    }
  }
  for (int d = 0; d < UALFD_OUTPUTS; d++) {
    w[50 + d] = bits(p->mean[d]);
    w[52 + d] = bits(p->explained[d]);
    w[54 + d] = bits(p->unexplained[d]);
  }
}

/* The fields the golden words do not hold follow from those they do. */
static int derived_fields_agree(const ualfd_prediction_t *p) {
  uint32_t best = 0;
  for (uint32_t k = 1; k < UALFD_MIXTURES; k++) {
    if (p->weights[k] > p->weights[best]) {
      best = k;
    }
  }
  int ok = p->map_component == best;
  for (int d = 0; d < UALFD_OUTPUTS; d++) {
    ok &= bits(p->map[d]) == bits(p->means[best][d]);
    ok &= bits(p->total[d]) == bits(p->explained[d] + p->unexplained[d]);
  }
  ok &= bits(p->explained_sum) == bits(0.0f + p->explained[0] + p->explained[1]);
  ok &= bits(p->unexplained_sum) == bits(0.0f + p->unexplained[0] + p->unexplained[1]);
  ok &= bits(p->total_sum) == bits(p->explained_sum + p->unexplained_sum);
  return ok;
}

static void check_f32_golden(const ualfd_check_blobs_t *b) {
  ualfd_error_t e;
  expect(ualfd_net_load(&ualfd_check_net, b->paper_f32, b->paper_f32_len, &e) == UALFD_OK, "golden f32 blob loads");
  uint32_t good = 0;
  for (uint32_t i = 0; i < GOLDEN_F32_CASES; i++) {
    float x[UALFD_INPUTS];
    for (int j = 0; j < UALFD_INPUTS; j++) {
      x[j] = real(golden_f32_input[i][j]);
    }
    ualfd_prediction_t p;
    ualfd_status_t s = ualfd_evaluate(&ualfd_check_net, x, &p, &e);
    int ok;
    if (golden_f32_has_output[i]) {
      uint32_t w[56];
      prediction_words(&p, w);
      ok = s == UALFD_OK && e.status == UALFD_OK && derived_fields_agree(&p);
      for (int j = 0; j < 56; j++) {
        ok &= w[j] == golden_f32_output[i][j];
      }
    } else {
      /* A non-finite input: an error code and an all-zero output. */
      ok = (s == UALFD_ERR_NON_FINITE_INPUT || s == UALFD_ERR_NON_FINITE_OUTPUT) && e.status == s &&
           all_zero(&p, sizeof p);
    }
    good += tally(ok, "golden f32 case", i);
  }
  summary("c golden f32", good, GOLDEN_F32_CASES);
}

static void check_fixed_golden(const ualfd_check_blobs_t *b) {
  ualfd_error_t e;
  expect(ualfd_qnet_load(&ualfd_check_qnet, b->paper_fixed, b->paper_fixed_len, &e) == UALFD_OK,
         "golden fixed blob loads");
  uint32_t good = 0;
  for (uint32_t i = 0; i < GOLDEN_FIXED_CASES; i++) {
    int32_t x[UALFD_INPUTS];
    for (int j = 0; j < UALFD_INPUTS; j++) {
      x[j] = (int32_t)golden_fixed_input[i][j];
    }
    ualfd_qprediction_t p;
    int ok = ualfd_qevaluate(&ualfd_check_qnet, x, &p, &e) == UALFD_OK;
    uint32_t w[80];
    for (int k = 0; k < UALFD_MIXTURES; k++) {
      w[k] = p.weights[k];
      for (int d = 0; d < UALFD_OUTPUTS; d++) {
        w[10 + 2 * k + d] = (uint32_t)p.means[k][d];
        w[30 + 4 * k + 2 * d] = (uint32_t)p.variances[k][d];
        w[31 + 4 * k + 2 * d] = (uint32_t)(p.variances[k][d] >> 32);
      }
    }
    for (int d = 0; d < UALFD_OUTPUTS; d++) {
      w[70 + d] = (uint32_t)p.mean[d];
      w[72 + 2 * d] = (uint32_t)p.explained[d];
      w[73 + 2 * d] = (uint32_t)(p.explained[d] >> 32);
      w[76 + 2 * d] = (uint32_t)p.unexplained[d];
      w[77 + 2 * d] = (uint32_t)(p.unexplained[d] >> 32);
    }
    for (int j = 0; j < 80; j++) {
      ok &= w[j] == golden_fixed_output[i][j];
    }
    ok &= p.explained_sum == p.explained[0] + p.explained[1] && p.map[0] == p.means[p.map_component][0];
    good += tally(ok, "golden fixed case", i);
  }
  summary("c golden fixed", good, GOLDEN_FIXED_CASES);
}

static ualfd_frame_t frame_of(const uint32_t w[14]) {
  ualfd_frame_t f;
  for (int i = 0; i < 3; i++) {
    f.front_m[i] = real(w[i]);
    f.back_m[i] = real(w[3 + i]);
  }
  f.lane_dev_m = real(w[6]);
  f.heading_dev_deg = real(w[7]);
  f.has_speed_front = (uint8_t)w[8];
  f.speed_front_m_s = real(w[9]);
  f.has_speed_back = (uint8_t)w[10];
  f.speed_back_m_s = real(w[11]);
  f.ego_speed_m_s = real(w[12]);
  f.counter = (uint8_t)w[13];
  return f;
}

/* One tick of `ctrl` on `frame` (NULL: lost) and one of `qctrl` on it as a
 * gateway converts it (a frame Q16.16 cannot carry ticks as faulty); 1 if
 * both calls returned UALFD_OK. */
static int tick_both(const ualfd_frame_t *frame, ualfd_telemetry_t *t, ualfd_qtelemetry_t *q, ualfd_error_t *e) {
  int ok = ualfd_controller_tick(&ctrl, frame, t, e) == UALFD_OK;
  if (frame == NULL) {
    return ok & (ualfd_qcontroller_tick(&qctrl, NULL, q, e) == UALFD_OK);
  }
  ualfd_qframe_t qf;
  ualfd_status_t s = ualfd_qframe_from_frame(frame, &qf, e);
  return ok & ((s == UALFD_OK ? ualfd_qcontroller_tick(&qctrl, &qf, q, e)
                              : ualfd_qcontroller_tick_faulty(&qctrl, s, q, e)) == UALFD_OK);
}

/* The paper family's recorded drive through both ticks, as qemu-cortex-m replays
 * it: UALfD's gate at the f32 blob's calibrated threshold for both. */
static void check_replay(const ualfd_check_blobs_t *b) {
  ualfd_error_t e;
  expect(ualfd_net_load(&ualfd_check_net, b->drive_f32, b->drive_f32_len, &e) == UALFD_OK, "drive f32 blob loads");
  expect(ualfd_qnet_load(&ualfd_check_qnet, b->drive_fixed, b->drive_fixed_len, &e) == UALFD_OK,
         "drive fixed blob loads");
  ualfd_net_info_t info;
  expect(ualfd_net_info(&ualfd_check_net, &info, &e) == UALFD_OK, "drive f32 blob info");
  ualfd_gate_t gate = {UALFD_GATE_EXPLAINED, info.has_safe_threshold ? info.ln_safe_threshold : UALFD_DEFAULT_LN_THRESHOLD,
                       UALFD_DEFAULT_MIN_FRONT_GAP_M};
  expect(ualfd_controller_init(&ctrl, &ualfd_check_net, NULL, &e) == UALFD_OK, "f32 controller init");
  expect(ualfd_qcontroller_init(&qctrl, &ualfd_check_qnet, &gate, &e) == UALFD_OK, "integer controller init");
  uint32_t good = 0;
  for (uint32_t i = 0; i < REPLAY_TICKS; i++) {
    ualfd_frame_t f = frame_of(replay_frame[i]);
    const ualfd_frame_t *frame = replay_has_frame[i] ? &f : NULL;
    ualfd_telemetry_t t;
    ualfd_qtelemetry_t q;
    int ok = tick_both(frame, &t, &q, &e);
    ok &= (uint32_t)(t.mode == UALFD_MODE_SAFE) == replay_f32[i][0] && t.reason == replay_f32[i][1] &&
          bits(t.v_m_s) == replay_f32[i][2] && bits(t.w_deg_s) == replay_f32[i][3];
    ok &= (uint32_t)(q.mode == UALFD_MODE_SAFE) == replay_integer[i][0] && q.reason == replay_integer[i][1] &&
          (uint32_t)q.v == replay_integer[i][2] && (uint32_t)q.w == replay_integer[i][3];
    good += tally(ok, "replay tick", i);
  }
  summary("c replay (f32 tick and integer tick)", good, REPLAY_TICKS);
}

/* The shipped feature densities beside the drive networks: their loads and
 * refusals, and both density controllers (NULL gate: the novelty gate at
 * each blob's calibrated threshold) over the recorded drive, which must
 * agree on the mode in at least 95 % of its ticks. */
static void check_density(const ualfd_check_blobs_t *b) {
  uint32_t before = failures;
  ualfd_error_t e;
  expect(ualfd_net_load(&ualfd_check_net, b->drive_f32, b->drive_f32_len, &e) == UALFD_OK, "drive f32 blob");
  expect(ualfd_qnet_load(&ualfd_check_qnet, b->drive_fixed, b->drive_fixed_len, &e) == UALFD_OK, "drive fixed blob");
  expect(ualfd_density_load(&ualfd_check_density, b->density_fixed, b->density_fixed_len, &e) ==
                 UALFD_ERR_FIELD_SIGNAL_KIND &&
             e.found == 4,
         "an integer density into an f32 one");
  expect(ualfd_density_load(&ualfd_check_density, b->drive_f32, b->drive_f32_len, &e) == UALFD_ERR_BAD_MAGIC,
         "a network blob into a density");
  expect(ualfd_controller_init_density(&ctrl, &ualfd_check_net, &ualfd_check_density, NULL, &e) ==
             UALFD_ERR_NOT_READY,
         "a density never loaded");
  expect(ualfd_density_load(&ualfd_check_density, b->density_f32, b->density_f32_len, &e) == UALFD_OK, "f32 density");
  expect(ualfd_qdensity_load(&ualfd_check_qdensity, b->density_fixed, b->density_fixed_len, &e) == UALFD_OK,
         "integer density");
  size_t n = b->density_fixed_len < sizeof corrupt ? b->density_fixed_len : sizeof corrupt;
  for (size_t i = 0; i < n; i++) {
    corrupt[i] = b->density_fixed[i];
  }
  corrupt[n / 2] ^= 0x10;
  expect(ualfd_qdensity_load(&ualfd_check_qdensity, corrupt, n, &e) == UALFD_ERR_CHECKSUM_MISMATCH,
         "a flipped density bit");
  expect(ualfd_controller_init_density(&ctrl, &ualfd_check_net, &ualfd_check_density, NULL, &e) == UALFD_OK,
         "f32 density controller");
  expect(ualfd_qcontroller_init_density(&qctrl, &ualfd_check_qnet, &ualfd_check_qdensity, NULL, &e) == UALFD_OK,
         "integer density controller");
  uint32_t same = 0;
  for (uint32_t i = 0; i < REPLAY_TICKS; i++) {
    ualfd_frame_t f = frame_of(replay_frame[i]);
    const ualfd_frame_t *frame = replay_has_frame[i] ? &f : NULL;
    ualfd_telemetry_t t;
    ualfd_qtelemetry_t q;
    int ok = tick_both(frame, &t, &q, &e);
    expect(ok && t.reason != UALFD_REASON_INFERENCE_ERROR && q.reason != UALFD_REASON_INFERENCE_ERROR,
           "density tick");
    same += t.mode == q.mode;
  }
  expect(same * 100u >= REPLAY_TICKS * 95u, "the two density gates agree on 95 % of the ticks");
  say("c density gate (f32 and integer, shipped densities): ");
  ualfd_check_print_u32(say, same);
  say("/");
  ualfd_check_print_u32(say, REPLAY_TICKS);
  say(" ticks in the same mode; loads and refusals ");
  say(failures == before ? "as documented\n" : "NOT as documented\n");
}

/* Every error path a caller can reach, each with its code and detail. */
static void check_errors(const ualfd_check_blobs_t *b) {
  uint32_t before = failures;
  ualfd_error_t e;
  ualfd_prediction_t p;
  float x[UALFD_INPUTS] = {0};

  /* A network never loaded, NULL and misaligned pointers. */
  expect(ualfd_evaluate(&empty_net, x, &p, &e) == UALFD_ERR_NOT_READY && all_zero(&p, sizeof p), "not ready");
  expect(ualfd_evaluate(NULL, x, &p, &e) == UALFD_ERR_NULL_POINTER, "NULL network");
  expect(ualfd_evaluate(&ualfd_check_net, NULL, &p, &e) == UALFD_ERR_NULL_POINTER, "NULL input");
  expect(ualfd_evaluate(&ualfd_check_net, x, NULL, &e) == UALFD_ERR_NULL_POINTER, "NULL output");
  expect(ualfd_net_load(NULL, b->paper_f32, b->paper_f32_len, &e) == UALFD_ERR_NULL_POINTER, "NULL storage");
  expect(ualfd_net_load(&ualfd_check_net, NULL, 10, &e) == UALFD_ERR_NULL_POINTER, "NULL blob");
  expect(ualfd_net_load((ualfd_net_t *)((uint8_t *)&ualfd_check_net + 4), b->paper_f32, b->paper_f32_len, &e) ==
             UALFD_ERR_MISALIGNED,
         "misaligned storage");

  /* The golden network, then NaN and infinite inputs: a code naming the
   * element, an all-zero output. */
  expect(ualfd_net_load(&ualfd_check_net, b->paper_f32, b->paper_f32_len, &e) == UALFD_OK, "reload");
  x[3] = real(0x7fc00000u);
  expect(ualfd_evaluate(&ualfd_check_net, x, &p, &e) == UALFD_ERR_NON_FINITE_INPUT && e.index == 3 &&
             all_zero(&p, sizeof p),
         "NaN input");
  x[3] = 0;
  x[6] = real(0xff800000u);
  expect(ualfd_evaluate(&ualfd_check_net, x, &p, &e) == UALFD_ERR_NON_FINITE_INPUT && e.index == 6, "-inf input");
  x[6] = 0;
  expect(ualfd_evaluate(&ualfd_check_net, x, &p, NULL) == UALFD_OK, "finite input, no detail");
  ualfd_prediction_t first = p;

  /* Rejected blobs: each code and its detail; the loaded network stays. */
  expect(ualfd_net_load(&ualfd_check_net, b->paper_f32, 3, &e) == UALFD_ERR_TRUNCATED, "3-byte blob");
  expect(ualfd_net_load(&ualfd_check_net, b->paper_f32, b->paper_f32_len - 1, &e) == UALFD_ERR_TRUNCATED &&
             e.found == (int64_t)b->paper_f32_len - 1 && e.expected == (int64_t)b->paper_f32_len,
         "truncated blob names found and needed bytes");
  expect(ualfd_net_load(&ualfd_check_net, b->paper_fixed, b->paper_fixed_len, &e) == UALFD_ERR_UNSUPPORTED_VERSION &&
             e.found == 2,
         "fixed blob into an f32 network");
  expect(ualfd_qnet_load(&ualfd_check_qnet, b->paper_f32, b->paper_f32_len, &e) == UALFD_ERR_UNSUPPORTED_VERSION &&
             e.found == 1,
         "f32 blob into a fixed network");
  size_t n = b->paper_fixed_len < sizeof corrupt ? b->paper_fixed_len : sizeof corrupt;
  for (size_t i = 0; i < n; i++) {
    corrupt[i] = b->paper_fixed[i];
  }
  corrupt[0] = 'X';
  expect(ualfd_qnet_load(&ualfd_check_qnet, corrupt, n, &e) == UALFD_ERR_BAD_MAGIC, "bad magic");
  corrupt[0] = b->paper_fixed[0];
  corrupt[n / 2] ^= 0x01;
  expect(ualfd_qnet_load(&ualfd_check_qnet, corrupt, n, &e) == UALFD_ERR_CHECKSUM_MISMATCH && e.found != e.expected,
         "flipped payload bit");
  expect(ualfd_evaluate(&ualfd_check_net, x, &p, &e) == UALFD_OK && e.status == UALFD_OK &&
             bits(p.explained_sum) == bits(first.explained_sum) && bits(p.mean[0]) == bits(first.mean[0]),
         "a rejected blob leaves the loaded network as it was");

  /* Controllers: never initialised, a gate out of range, faults. */
  ualfd_telemetry_t t;
  expect(ualfd_controller_tick(&empty_ctrl, NULL, &t, &e) == UALFD_ERR_NOT_READY && all_zero(&t, sizeof t),
         "controller not initialised");
  ualfd_gate_t gate = {7, -2.0f, 1.5f};
  expect(ualfd_controller_init(&ctrl, &ualfd_check_net, &gate, &e) == UALFD_ERR_INVALID_ARGUMENT && e.index == 0 &&
             e.found == 7,
         "unknown gate kind");
  gate.kind = UALFD_GATE_EXPLAINED;
  gate.ln_threshold = real(0x7fc00000u);
  expect(ualfd_controller_init(&ctrl, &ualfd_check_net, &gate, &e) == UALFD_ERR_INVALID_ARGUMENT && e.index == 1,
         "NaN gate threshold");
  expect(ualfd_controller_init(&ctrl, &empty_net, NULL, &e) == UALFD_ERR_NOT_READY, "controller on an unloaded net");
  expect(ualfd_controller_init(&ctrl, NULL, NULL, &e) == UALFD_OK, "controller without a network");
  ualfd_frame_t f = {{60, 40, 60}, {60, 30, 60}, 0, 0, 25, 25, 25, 1, 1, 1};
  expect(ualfd_controller_tick(&ctrl, &f, &t, &e) == UALFD_OK && t.mode == UALFD_MODE_SAFE &&
             t.reason == UALFD_REASON_NO_NETWORK && t.ran_network == 0 && t.inference_status == UALFD_OK,
         "no network: safe mode");
  f.lane_dev_m = real(0x7fc00000u);
  ualfd_qframe_t qf;
  expect(ualfd_qframe_from_frame(&f, &qf, &e) == UALFD_ERR_NON_FINITE_SENSOR && all_zero(&qf, sizeof qf),
         "NaN frame value");
  ualfd_qtelemetry_t q;
  expect(ualfd_qcontroller_init(&qctrl, &ualfd_check_qnet, NULL, &e) == UALFD_OK, "integer controller");
  expect(ualfd_qcontroller_tick_faulty(&qctrl, UALFD_ERR_NON_FINITE_SENSOR, &q, &e) == UALFD_OK &&
             q.reason == UALFD_REASON_NON_FINITE_SENSOR && q.mode == UALFD_MODE_SAFE,
         "faulty frame: safe mode, its reason");
  f.lane_dev_m = 100;
  expect(ualfd_qframe_from_frame(&f, &qf, &e) == UALFD_OK && ualfd_qcontroller_tick(&qctrl, &qf, &q, &e) == UALFD_OK &&
             q.reason == UALFD_REASON_OUT_OF_RANGE_SENSOR,
         "out-of-range frame value: the tick says so");
  expect(ualfd_qcontroller_tick_faulty(&qctrl, UALFD_ERR_TRUNCATED, &q, &e) == UALFD_ERR_INVALID_ARGUMENT,
         "a fault that is no frame fault");

  /* Every status has a name; an unknown code says so. */
  static const int32_t codes[] = {0,  1,  2,  3,  4,  10, 11, 12, 13, 14, 15, 16, 17, 20, 21, 22, 23,
                                  24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 39, 40, 41, 49, 50, 51};
  for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++) {
    const char *name = ualfd_status_name(codes[i]);
    expect(name[0] == 'U' && name[1] == 'A', "status name");
  }
  expect(ualfd_status_name(5)[0] == 'u', "unknown status");
  say("c error paths: ");
  say(failures == before ? "all" : "NOT all");
  say(" return their documented status and detail\n");
}

/* Signed blobs: both load with the test key at their model version; every
 * refusal has its status and detail, and a refused load leaves the loaded
 * network and the version out-parameter untouched. */
static void check_signed(const ualfd_check_blobs_t *b) {
  uint32_t before = failures;
  ualfd_error_t e;
  uint32_t version = 0;
  expect(ualfd_net_load_signed(&ualfd_check_net, b->signed_f32, b->signed_f32_len, test_public_key, TEST_MODEL_VERSION,
                               &version, &e) == UALFD_OK &&
             version == TEST_MODEL_VERSION,
         "signed f32 blob loads, its version reported");
  version = 0;
  expect(ualfd_qnet_load_signed(&ualfd_check_qnet, b->signed_fixed, b->signed_fixed_len, test_public_key, 0, &version,
                                &e) == UALFD_OK &&
             version == TEST_MODEL_VERSION,
         "signed fixed-point blob loads above the minimum");
  expect(ualfd_qnet_load_signed(&ualfd_check_qnet, b->signed_fixed, b->signed_fixed_len, test_public_key, 0, NULL,
                                &e) == UALFD_OK,
         "the version out-parameter may be NULL");
  version = 99;
  expect(ualfd_net_load_signed(&ualfd_check_net, b->signed_f32, b->signed_f32_len, test_public_key,
                               TEST_MODEL_VERSION + 1, &version, &e) == UALFD_ERR_ROLLED_BACK &&
             e.found == TEST_MODEL_VERSION && e.expected == TEST_MODEL_VERSION + 1 && version == 99,
         "rolled back: refused with its version and the minimum");
  expect(ualfd_net_load_signed(&ualfd_check_net, b->signed_f32, b->signed_f32_len, other_public_key, 0, NULL, &e) ==
             UALFD_ERR_WRONG_KEY,
         "another key: wrong key");
  /* One flipped bit in the payload of a copy of the signed fixed-point blob. */
  size_t n = b->signed_fixed_len < sizeof corrupt ? b->signed_fixed_len : sizeof corrupt;
  for (size_t i = 0; i < n; i++) {
    corrupt[i] = b->signed_fixed[i];
  }
  corrupt[n / 2] ^= 0x04;
  expect(ualfd_qnet_load_signed(&ualfd_check_qnet, corrupt, n, test_public_key, 0, NULL, &e) ==
             UALFD_ERR_BAD_SIGNATURE,
         "tampered: bad signature");
  corrupt[n / 2] ^= 0x04;
  corrupt[n - 1] ^= 0x80;
  expect(ualfd_qnet_load_signed(&ualfd_check_qnet, corrupt, n, test_public_key, 0, NULL, &e) ==
             UALFD_ERR_BAD_SIGNATURE,
         "tampered signature: bad signature");
  expect(ualfd_qnet_load_signed(&ualfd_check_qnet, b->signed_fixed, b->signed_fixed_len - 1, test_public_key, 0, NULL,
                                &e) == UALFD_ERR_TRUNCATED,
         "truncated signed blob");
  expect(ualfd_net_load_signed(&ualfd_check_net, b->paper_f32, b->paper_f32_len, test_public_key, 0, NULL, &e) ==
             UALFD_ERR_BAD_MAGIC,
         "an unsigned blob is not a signed one");
  /* A genuine signed blob whose inner blob is of the other kind: the inner loader's status. */
  expect(ualfd_net_load_signed(&ualfd_check_net, b->signed_fixed, b->signed_fixed_len, test_public_key, 0, NULL, &e) ==
             UALFD_ERR_UNSUPPORTED_VERSION,
         "signed fixed-point blob into f32 storage");
  uint8_t not_a_point[32] = {2};
  expect(ualfd_net_load_signed(&ualfd_check_net, b->signed_f32, b->signed_f32_len, not_a_point, 0, NULL, &e) ==
             UALFD_ERR_INVALID_PUBLIC_KEY,
         "a public key that is no curve point");
  expect(ualfd_net_load_signed(&ualfd_check_net, b->signed_f32, b->signed_f32_len, NULL, 0, NULL, &e) ==
             UALFD_ERR_NULL_POINTER,
         "NULL public key");
  /* The refusals left the network loaded: it still evaluates. */
  float x[UALFD_INPUTS] = {0};
  ualfd_prediction_t p;
  expect(ualfd_evaluate(&ualfd_check_net, x, &p, &e) == UALFD_OK, "the loaded network survives the refusals");
  static const int32_t codes[] = {60, 61, 62, 63, 69};
  for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++) {
    expect(ualfd_status_name(codes[i])[0] == 'U', "signed status name");
  }
  say("c signed blobs: ");
  say(failures == before ? "all" : "NOT all");
  say(" load or are refused with their documented status\n");
}

uint32_t ualfd_check_all(const ualfd_check_blobs_t *blobs, ualfd_check_print_t print) {
  say = print;
  failures = 0;
  check_replay(blobs);
  check_errors(blobs);
  check_density(blobs);
  check_signed(blobs);
  check_f32_golden(blobs);
  check_fixed_golden(blobs);
  return failures;
}
