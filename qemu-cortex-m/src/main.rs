//! Cortex-M4F firmware for QEMU `mps2-an386`: evaluates the paper-sized
//! network (weights in flash) on the golden inputs, checks every output bit
//! against the host's, and reports instructions per inference and stack use.
//!
//! Run: `./run.sh` (or `cargo run --release` in this folder). Exit status is
//! non-zero on any mismatch.
#![no_std]
#![no_main]

use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use mdn_core::__kernels as kernel;
use mdn_core::blob::Section;
use mdn_core::fixed::{QPaperNetwork, QPrediction, QScratch};
use mdn_core::novelty::{
    Coreset, CoresetParts, FeatureDensity, FeatureDensityParts, QCoreset, QCoresetParts, QFeatureDensity,
    QFeatureDensityParts,
};
use mdn_core::{PaperNetwork, Scratch};
use panic_semihosting as _;
use ualfd_controller::fixed::{QController, QInput, QSensorFrame};
use ualfd_controller::{heading_controller, Controller, Ensemble, Gate, PolicyNet, SensorFrame};

use qemu_cortex_m::systick::{hundredths, instructions, spread, INSTRUCTIONS_PER_TICK};
use qemu_cortex_m::{signed_check, stack};
use ualfd_test_vectors::rng::SplitMix64;
use ualfd_test_vectors::{golden_words, replay_words};

static NET: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
type GoldenCase = ([u32; 7], Option<[u32; 56]>);
static CASES: &[GoldenCase] = include!(concat!(env!("OUT_DIR"), "/golden_cases.rs"));
static QNET: QPaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_qnet.rs"));
type FixedCase = ([u32; 7], [u32; 80]);
static QCASES: &[FixedCase] = include!(concat!(env!("OUT_DIR"), "/golden_fixed_cases.rs"));

static DRIVE_NET: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/drive_net.rs"));
static DRIVE_QNET: QPaperNetwork = include!(concat!(env!("OUT_DIR"), "/drive_qnet.rs"));
type ReplayTick = (Option<[u32; 14]>, [u32; 4], [u32; 4], [u32; 4]);
static REPLAY: &[ReplayTick] = include!(concat!(env!("OUT_DIR"), "/drive_replay_ticks.rs"));

/// The speed-aware family's driving network (10 features, 3 outputs) and its drive.
type SpeedNetwork = mdn_core::Network<10, 256, 256, 10, 3>;
type QSpeedNetwork = mdn_core::fixed::QNetwork<10, 256, 256, 10, 3>;
static SPEED_NET: SpeedNetwork = include!(concat!(env!("OUT_DIR"), "/speed_net.rs"));
static SPEED_QNET: QSpeedNetwork = include!(concat!(env!("OUT_DIR"), "/speed_qnet.rs"));
static SPEED_REPLAY: &[ReplayTick] = include!(concat!(env!("OUT_DIR"), "/speed_replay_ticks.rs"));

/// A deep ensemble of M = 5 paper networks in flash, as the
/// distribution-shift study runs it (`ualfd_controller::Ensemble`): the
/// golden network five times, as five statics, so that the flash figure is
/// five networks'. The cost of an inference does not depend on the weights.
const ENSEMBLE_M: usize = 5;
static MEMBER_1: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
static MEMBER_2: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
static MEMBER_3: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
static MEMBER_4: PaperNetwork = include!(concat!(env!("OUT_DIR"), "/paper_net.rs"));
static ENSEMBLE: Ensemble<&PaperNetwork, ENSEMBLE_M> =
    Ensemble { members: [&NET, &MEMBER_1, &MEMBER_2, &MEMBER_3, &MEMBER_4] };

/// The integer ensemble (M = 5) in the integer tick's arithmetic: the
/// fixed-point golden network five times by reference (the instructions are
/// five networks' whichever weights they hold; its flash is stated as five
/// networks', not linked, to stay within QEMU's 4 MiB).
static QENSEMBLE: Ensemble<&QPaperNetwork, ENSEMBLE_M> = Ensemble { members: [&QNET; ENSEMBLE_M] };

#[inline(never)]
#[no_mangle]
pub fn qensemble_infer(
    x: &[i32; 7],
    scratch: &mut QScratch<256, 256>,
) -> Result<ualfd_controller::Inference<i32>, ualfd_controller::InferenceError> {
    PolicyNet::<i32>::infer(&QENSEMBLE, x, scratch)
}

#[inline(never)]
#[no_mangle]
pub fn ensemble_infer(x: &[f32; 7]) -> Result<ualfd_controller::Inference, ualfd_controller::InferenceError> {
    let mut scratch = Scratch::new();
    ENSEMBLE.infer(x, &mut scratch)
}

/// The novelty signals at the distribution-shift study's sizes
/// (`ualfd_studies::eval::{CORESET_ROWS, DENSITY_RANK, DENSITY_COMPONENTS}`),
/// in flash. Their cost does not depend on their values but for one store
/// per new nearest row or component: the coreset's rows come nearer to the
/// origin one by one, so that every row is a new nearest for an input there.
const CORESET_ROWS: usize = 2048;
const DENSITY_RANK: usize = 16;
const DENSITY_COMPONENTS: usize = 8;
static CORESET: Coreset<7, CORESET_ROWS> = match Coreset::from_parts(CoresetParts {
    input_mean: [0.0; 7],
    input_std: [1.0; 7],
    rows_z: approaching_rows(),
    rows: CORESET_ROWS,
}) {
    Ok(c) => c,
    Err(_) => panic!("the coreset's parts are valid"),
};
static DENSITY: FeatureDensity<256, DENSITY_RANK, DENSITY_COMPONENTS> =
    match FeatureDensity::from_parts(FeatureDensityParts {
        mean: [0.0; 256],
        basis: unit_rows(),
        centres: [[0.0; DENSITY_RANK]; DENSITY_COMPONENTS],
        precisions: [[1.0; DENSITY_RANK]; DENSITY_COMPONENTS],
        offsets: [0.0; DENSITY_COMPONENTS],
        residual_precision: 1.0,
    }) {
        Ok(d) => d,
        Err(_) => panic!("the density's parts are valid"),
    };

/// Row `i` at `(N − i) · 10⁻³` in every coordinate.
const fn approaching_rows() -> [[f32; 7]; CORESET_ROWS] {
    let mut rows = [[0.0; 7]; CORESET_ROWS];
    let mut i = 0;
    while i < CORESET_ROWS {
        rows[i] = [(CORESET_ROWS - i) as f32 * 1e-3; 7];
        i += 1;
    }
    rows
}

/// The first `DENSITY_RANK` unit vectors of the 256 features.
const fn unit_rows() -> [[f32; 256]; DENSITY_RANK] {
    let mut rows = [[0.0; 256]; DENSITY_RANK];
    let mut i = 0;
    while i < DENSITY_RANK {
        rows[i][i] = 1.0;
        i += 1;
    }
    rows
}

/// The integer twins at the same sizes: rows in Q10, the features in Q15.
static QCORESET: QCoreset<7, CORESET_ROWS> = match QCoreset::from_parts(QCoresetParts {
    input_offset: [0; 7],
    input_scale: [1; 7],
    input_shift: [4; 7],
    rows_z: approaching_rows_q10(),
    rows: CORESET_ROWS,
}) {
    Ok(c) => c,
    Err(_) => panic!("the integer coreset's parts are valid"),
};
static QDENSITY: QFeatureDensity<256, DENSITY_RANK, DENSITY_COMPONENTS> =
    QFeatureDensity::from_parts(QFeatureDensityParts {
        mean: [0; 256],
        basis: unit_rows_q30(),
        centres: [[0; DENSITY_RANK]; DENSITY_COMPONENTS],
        precisions: [[1 << 8; DENSITY_RANK]; DENSITY_COMPONENTS],
        offsets: [0; DENSITY_COMPONENTS],
        residual_precision: 1 << 8,
    });

/// [`approaching_rows`] in Q10.
const fn approaching_rows_q10() -> [[i16; 7]; CORESET_ROWS] {
    let mut rows = [[0; 7]; CORESET_ROWS];
    let mut i = 0;
    while i < CORESET_ROWS {
        rows[i] = [(CORESET_ROWS - i) as i16; 7];
        i += 1;
    }
    rows
}

/// [`unit_rows`] in Q15.
const fn unit_rows_q30() -> [[i32; 256]; DENSITY_RANK] {
    let mut rows = [[0; 256]; DENSITY_RANK];
    let mut i = 0;
    while i < DENSITY_RANK {
        rows[i][i] = 1 << 30;
        i += 1;
    }
    rows
}

#[inline(never)]
#[no_mangle]
pub fn qcoreset_distance(x: &[i32; 7]) -> u64 {
    QCORESET.distance_sq_q32(x)
}

#[inline(never)]
#[no_mangle]
pub fn qdensity_score(h: &[i16; 256]) -> u64 {
    QDENSITY.score_q32(h)
}

#[inline(never)]
#[no_mangle]
pub fn coreset_distance(x: &[f32; 7]) -> Result<f32, mdn_core::Error> {
    CORESET.distance_sq(x)
}

#[inline(never)]
#[no_mangle]
pub fn density_score(h: &[f32; 256]) -> Result<f32, mdn_core::Error> {
    DENSITY.score(h)
}

/// Replays `ticks` through the controller with the f32 network `f` and the
/// fixed-point network `q`, and through the integer controller tick with
/// `q`, all behind UALfD's gate at `f`'s calibrated threshold; returns the
/// ticks whose telemetry differs from the host's.
fn replay_drive<F: PolicyNet, Q: PolicyNet + PolicyNet<i32>>(
    f: &F,
    q: &Q,
    threshold: Option<f32>,
    ticks: &[ReplayTick],
) -> u32 {
    let gate = Gate::UALFD.with_threshold(threshold);
    let mut cf = Controller::new(Some(f), gate);
    let mut cq = Controller::<Q, f32>::new(Some(q), gate);
    let mut ci = QController::new(Some(q), gate);
    let mut failures = 0u32;
    for (i, (frame, want_f32, want_fixed, want_integer)) in ticks.iter().enumerate() {
        let frame = frame.as_ref().map(replay_words::frame_of);
        let a = replay_words::telemetry_words(&cf.tick(frame.as_ref()));
        let b = replay_words::telemetry_words(&cq.tick(frame.as_ref()));
        let c = replay_words::integer_telemetry_words(&replay_words::integer_tick(&mut ci, frame.as_ref()));
        if a != *want_f32 || b != *want_fixed || c != *want_integer {
            failures += 1;
            hprintln!(
                "MISMATCH replay tick {} (f32 {}, fixed {}, integer {})",
                i,
                a == *want_f32,
                b == *want_fixed,
                c == *want_integer
            );
        }
    }
    failures
}

/// The float ABI of this build: the same source runs hard- and soft-float.
const TARGET: &str =
    if cfg!(target_abi = "eabihf") { "thumbv7em-none-eabihf (FPU)" } else { "thumbv7em-none-eabi (soft-float)" };

/// Stack bytes painted for the stack figures (the machine has 4 MiB of RAM).
const PAINT_BYTES: usize = 32 * 1024;

#[inline(never)]
#[no_mangle]
pub fn infer(x: &[f32; 7]) -> Result<mdn_core::Prediction<10, 2>, mdn_core::Error> {
    let mut scratch = Scratch::new();
    NET.evaluate(core::hint::black_box(x), &mut scratch)
}

/// The fixed-point forward pass: no floating-point operation inside (CI
/// checks this function's soft-float build for `__aeabi_f*`/`__aeabi_d*`).
#[inline(never)]
#[no_mangle]
pub fn infer_fixed(x: &[i32; 7], scratch: &mut QScratch<256, 256>) -> QPrediction<10, 2> {
    QNET.evaluate(core::hint::black_box(x), scratch)
}

/// One integer controller tick with the paper family's fixed-point driving
/// network: no floating-point operation inside (CI checks this function's
/// soft-float build, as for [`infer_fixed`]; the WCET loop and the replay
/// run the same `QController::tick_input`).
#[inline(never)]
#[no_mangle]
pub fn integer_tick(c: &mut QController<'_, QPaperNetwork>, input: QInput<'_>) -> ualfd_controller::fixed::QTelemetry {
    c.tick_input(input)
}

/// [`qensemble_infer`] with its scratch on the stack (for the stack figure).
#[inline(never)]
fn qensemble_own_scratch(x: &[i32; 7]) -> Result<ualfd_controller::Inference<i32>, ualfd_controller::InferenceError> {
    let mut scratch = QScratch::new();
    qensemble_infer(x, core::hint::black_box(&mut scratch))
}

/// [`infer_fixed`] with its scratch on the stack (for the stack figure).
#[inline(never)]
fn infer_fixed_own_scratch(x: &[i32; 7]) -> QPrediction<10, 2> {
    let mut scratch = QScratch::new();
    infer_fixed(x, core::hint::black_box(&mut scratch))
}

/// One f32 inference of a network the compiler knows only by reference, as
/// a library call sees a network loaded at run time (the C API's case; the
/// figures above let the compiler use `NET`'s address as a constant).
#[inline(never)]
fn infer_by_ref(net: &PaperNetwork, x: &[f32; 7]) -> Result<mdn_core::Prediction<10, 2>, mdn_core::Error> {
    let mut scratch = Scratch::new();
    net.evaluate(x, &mut scratch)
}

/// [`infer_by_ref`] for the fixed-point network, its scratch on the stack.
#[inline(never)]
fn infer_fixed_by_ref(net: &QPaperNetwork, x: &[i32; 7]) -> QPrediction<10, 2> {
    let mut scratch = QScratch::new();
    net.evaluate(x, &mut scratch)
}

/// WCET input `i` of `n`: random valid frames, then edge values (every gap 0
/// or at the range, extreme deviations), then invalid ones (NaN, ∞, out of
/// range) and lost frames.
fn wcet_frame(rng: &mut SplitMix64, i: usize, n: usize) -> Option<SensorFrame> {
    let mut f = SensorFrame {
        front_m: [0.0; 3],
        back_m: [0.0; 3],
        lane_dev_m: 0.0,
        heading_dev_deg: 0.0,
        speed_front_m_s: None,
        speed_back_m_s: None,
        ego_speed_m_s: 0.0,
        counter: 0,
    };
    for g in f.front_m.iter_mut().chain(f.back_m.iter_mut()) {
        *g = rng.uniform(0.0, 60.0);
    }
    f.lane_dev_m = rng.uniform(-2.0, 2.0);
    f.heading_dev_deg = rng.uniform(-30.0, 30.0);
    f.speed_front_m_s = (rng.next_u64() & 1 == 0).then(|| rng.uniform(0.0, 30.0));
    f.speed_back_m_s = (rng.next_u64() & 1 == 0).then(|| rng.uniform(0.0, 30.0));
    f.ego_speed_m_s = rng.uniform(0.0, 30.0);
    let edge = n * 8 / 10;
    let invalid = n * 9 / 10;
    if i >= edge && i < invalid {
        let bits = rng.next_u64();
        for (k, g) in f.front_m.iter_mut().chain(f.back_m.iter_mut()).enumerate() {
            *g = if bits >> k & 1 == 0 { 0.0 } else { 60.0 };
        }
        f.lane_dev_m = if bits >> 8 & 1 == 0 { -7.5 } else { 7.5 };
        f.heading_dev_deg = if bits >> 9 & 1 == 0 { -90.0 } else { 90.0 };
        f.ego_speed_m_s = if bits >> 10 & 1 == 0 { 0.0 } else { 60.0 };
    } else if i >= invalid {
        match i % 4 {
            0 => f.front_m[1] = f32::NAN,
            1 => f.lane_dev_m = f32::INFINITY,
            2 => f.back_m[0] = -1.0,
            _ => return None,
        }
    }
    Some(f)
}

/// (min, max) of the instructions of one stage over the WCET inputs.
#[derive(Clone, Copy)]
struct Span {
    lo: u32,
    hi: u32,
}

impl Span {
    const EMPTY: Span = Span { lo: u32::MAX, hi: 0 };

    fn add(&mut self, n: u32) {
        self.lo = self.lo.min(n);
        self.hi = self.hi.max(n);
    }

    /// (max − min) / min in hundredths of a percent.
    fn spread(self) -> u32 {
        ((self.hi.saturating_sub(self.lo)) as u64 * 10_000 / self.lo.max(1) as u64) as u32
    }
}

/// WCET of the controller tick over the WCET inputs, and of its parts.
struct Wcet {
    /// Whole tick (frame check, inference, decomposition, gate, controller)
    /// over the frames that run the network.
    tick: Span,
    /// `PolicyNet::infer` alone (with its f32 conversions) over the same frames.
    infer: Span,
    /// Max of the whole tick over all inputs.
    all_hi: u32,
    /// Frames that ran the network.
    ran: u32,
}

/// The frame one tick before `f` that `f` plausibly follows: the own lane's
/// gaps and the lateral deviation moved back by the measured speeds and the
/// heading, as `ualfd_controller::plausibility` predicts them, then kept
/// within the valid ranges (an edge input's predecessor would otherwise be
/// out of range, and the measured tick would be a first frame, which skips
/// the comparison).
fn one_tick_before(f: &SensorFrame) -> SensorFrame {
    use ualfd_controller::frame::MAX_LANE_DEV_M;
    let dt = ualfd_controller::TICK_S;
    let range = ualfd_controller::SENSING_RANGE_M;
    let mut p = SensorFrame { counter: f.counter.wrapping_sub(1), ..*f };
    if let Some(v) = f.speed_front_m_s {
        p.front_m[1] = (f.front_m[1] - (v - f.ego_speed_m_s) * dt).clamp(0.0, range);
    }
    if let Some(v) = f.speed_back_m_s {
        p.back_m[1] = (f.back_m[1] + (v - f.ego_speed_m_s) * dt).clamp(0.0, range);
    }
    p.lane_dev_m = (f.lane_dev_m + f.ego_speed_m_s * libm::sinf(f.heading_dev_deg.to_radians()) * dt)
        .clamp(-MAX_LANE_DEV_M, MAX_LANE_DEV_M);
    p
}

/// Instructions of one controller tick for each WCET input, and of the
/// network call inside it. `new` makes a controller, `prepare` turns a frame
/// into the tick's input outside the measured call (the integer tick's frame
/// is converted to Q16.16 first, as a sensor gateway would), `run` ticks
/// (returning whether the network ran) and `infer` runs the network alone on
/// the input's features.
fn wcet_with<C, I>(
    syst: &mut SYST,
    mut new: impl FnMut() -> C,
    prepare: impl Fn(Option<&SensorFrame>) -> I,
    mut run: impl FnMut(&mut C, &I) -> bool,
    mut infer: impl FnMut(&I),
) -> Wcet {
    const N_INPUTS: usize = 1200;
    let mut rng = SplitMix64(0x5EED);
    let mut w = Wcet { tick: Span::EMPTY, infer: Span::EMPTY, all_hi: 0, ran: 0 };
    for i in 0..N_INPUTS {
        let frame = wcet_frame(&mut rng, i, N_INPUTS);
        // A fresh controller each time, primed with the frame one tick
        // earlier that this one plausibly follows: the measured tick then runs
        // the plausibility comparison (a controller's first frame skips it).
        let mut c = new();
        if let Some(f) = frame {
            run(&mut c, &prepare(Some(&one_tick_before(&f))));
        }
        let input = prepare(frame.as_ref());
        let (ran, ticks) = instructions(syst, || run(&mut c, core::hint::black_box(&input)));
        let n = ticks * INSTRUCTIONS_PER_TICK;
        w.all_hi = w.all_hi.max(n);
        if ran {
            w.tick.add(n);
            w.ran += 1;
            let (_, ticks) = instructions(syst, || infer(core::hint::black_box(&input)));
            w.infer.add(ticks * INSTRUCTIONS_PER_TICK);
        }
    }
    w
}

/// [`wcet_with`] for the f32 controller tick around `net` (f32 or integer).
fn wcet<N: PolicyNet>(syst: &mut SYST, net: &N, gate: Gate) -> Wcet {
    let mut scratch = N::scratch();
    wcet_with(
        syst,
        || Controller::new(Some(net), gate),
        |f| f.copied(),
        |c, f| c.tick(f.as_ref()).variances.is_some(),
        |f| {
            if let Some(f) = f {
                let _ = core::hint::black_box(net.infer(&f.features(), &mut scratch));
            }
        },
    )
}

/// [`wcet_with`] for the integer controller tick ([`integer_tick`]) around
/// `net`.
fn wcet_integer(syst: &mut SYST, net: &QPaperNetwork, gate: Gate) -> Wcet {
    let mut scratch = <QPaperNetwork as PolicyNet<i32>>::scratch();
    wcet_with(
        syst,
        || QController::new(Some(net), gate),
        |f| f.map(QSensorFrame::from_frame),
        |c, q| integer_tick(c, QInput::of(q)).variances.is_some(),
        |q| {
            if let Some(Ok(f)) = q {
                let _ = core::hint::black_box(PolicyNet::<i32>::infer(net, &f.features(), &mut scratch));
            }
        },
    )
}

/// Instructions of `f` on each finite f32 golden input: (median, min, max).
fn over_finite_cases(syst: &mut SYST, mut f: impl FnMut(&[f32; 7])) -> (u32, u32, u32) {
    let mut counts = [0u32; 64];
    let mut n = 0;
    for (input, want) in CASES.iter() {
        if want.is_some() && n < counts.len() {
            let x = input.map(f32::from_bits);
            let (_, ticks) = instructions(syst, || f(&x));
            counts[n] = ticks * INSTRUCTIONS_PER_TICK;
            n += 1;
        }
    }
    spread(&mut counts[..n])
}

/// Instructions of `f` on each fixed-point golden input: (median, min, max).
fn over_fixed_cases(syst: &mut SYST, mut f: impl FnMut(&[i32; 7])) -> (u32, u32, u32) {
    let mut counts = [0u32; 64];
    let n = QCASES.len().min(counts.len());
    for (c, (input, _)) in counts.iter_mut().zip(QCASES.iter()) {
        let x = input.map(|w| w as i32);
        let (_, ticks) = instructions(syst, || f(&x));
        *c = ticks * INSTRUCTIONS_PER_TICK;
    }
    spread(&mut counts[..n])
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap();
    qemu_cortex_m::systick::start(&mut cp.SYST);
    let syst = &mut cp.SYST;

    hprintln!("target: {}", TARGET);
    // 1. Golden check, bit for bit.
    let mut failures = 0u32;
    for (i, (input, want)) in CASES.iter().enumerate() {
        let x = input.map(f32::from_bits);
        let got = infer(&x).ok().map(|p| golden_words::prediction_words(&p));
        if got != *want {
            failures += 1;
            hprintln!("MISMATCH golden case {}", i);
        }
    }
    hprintln!("golden: {}/{} cases bit-exact", CASES.len() as u32 - failures, CASES.len());

    // 2. Instructions per inference (median over the finite golden inputs).
    let (median, min, max) = over_finite_cases(syst, |x| {
        let _ = infer(x);
    });
    let macs = PaperNetwork::MACS as u32;
    hprintln!(
        "inference: median {} instructions (min {}, max {}) for {} multiply-adds = {}.{:02} instructions/MAC",
        median,
        min,
        max,
        macs,
        hundredths(median, macs) / 100,
        hundredths(median, macs) % 100
    );

    // 3. Where the instructions go: each stage of the forward pass alone.
    let z = [0.25f32; 7];
    let mut h1 = [0.0f32; 256];
    let mut h2 = [0.0f32; 256];
    // The stored (tiled) layers, looked up before the counts.
    let s = |section| NET.section(section);
    let (w1, b1, w2, b2) = (s(Section::W1), s(Section::B1), s(Section::W2), s(Section::B2));
    let heads_wb = [
        (s(Section::LogitW), s(Section::LogitB)),
        (s(Section::MeanW), s(Section::MeanB)),
        (s(Section::VarW), s(Section::VarB)),
    ];
    let (_, l1) = instructions(syst, || kernel::dense_tanh(w1, b1, core::hint::black_box(&z), &mut h1));
    let (_, l2) = instructions(syst, || kernel::dense_tanh(w2, b2, core::hint::black_box(&h1), &mut h2));
    let (_, l2_plain) = instructions(syst, || kernel::dense(w2, b2, core::hint::black_box(&h1), &mut h2));
    let mut logits = [0.0f32; 10];
    let mut heads = [[0.0f32; 2]; 20];
    let (_, hd) = instructions(syst, || {
        let h2 = core::hint::black_box(&h2);
        let [(lw, lb), (mw, mb), (vw, vb)] = heads_wb;
        kernel::dense(lw, lb, h2, &mut logits);
        kernel::dense(mw, mb, h2, heads[..10].as_flattened_mut());
        kernel::dense(vw, vb, h2, heads[10..].as_flattened_mut());
    });
    core::hint::black_box((&logits, &heads));
    let per_mac = |ticks: u32, macs: u32| {
        let i = ticks * INSTRUCTIONS_PER_TICK;
        (i, hundredths(i, macs) / 100, hundredths(i, macs) % 100)
    };
    let (i, a, b) = per_mac(l1, 7 * 256);
    hprintln!("stage layer 1 (7x256 + tanh): {} instructions, {}.{:02}/MAC", i, a, b);
    let (i, a, b) = per_mac(l2, 256 * 256);
    hprintln!("stage layer 2 (256x256 + tanh): {} instructions, {}.{:02}/MAC", i, a, b);
    let (i, a, b) = per_mac(l2_plain, 256 * 256);
    hprintln!("kernel 256x256 dense (no tanh): {} instructions, {}.{:02}/MAC", i, a, b);
    let (i, a, b) = per_mac(hd, 256 * 50);
    hprintln!("stage heads (256x50): {} instructions, {}.{:02}/MAC", i, a, b);
    let (_, l2_portable) = instructions(syst, || kernel::dense_portable(w2, b2, core::hint::black_box(&h1), &mut h2));
    let (i, a, b) = per_mac(l2_portable, 256 * 256);
    hprintln!("kernel 256x256 portable loop (the reference): {} instructions, {}.{:02}/MAC", i, a, b);
    let kf = qemu_cortex_m::kernel_check::compare_random_f32_layers(0x5EED_F032, 400);
    hprintln!(
        "f32 kernel vs portable: {}/{} random layers bit-exact ({} with subnormal to 2^40 values)",
        kf.layers - kf.mismatches,
        kf.layers,
        kf.extreme
    );

    // 3b. The novelty signals beside one inference: the coreset distance on
    // the golden inputs, the feature density on the features each leaves.
    let (coreset, _, _) = over_finite_cases(syst, |x| {
        let _ = coreset_distance(x);
    });
    let mut features = Scratch::<256, 256>::new();
    let mut counts = [0u32; 64];
    let mut n = 0;
    for (input, want) in CASES.iter() {
        if want.is_some() && n < counts.len() {
            let _ = NET.evaluate(&input.map(f32::from_bits), &mut features);
            let h = *features.features();
            let (_, ticks) = instructions(syst, || density_score(core::hint::black_box(&h)));
            counts[n] = ticks * INSTRUCTIONS_PER_TICK;
            n += 1;
        }
    }
    let (density, _, _) = spread(&mut counts[..n]);
    for (name, n) in
        [("coreset distance (2048 rows x 7)", coreset), ("feature density (16 x 256, 8 components)", density)]
    {
        let r = hundredths(median + n, median);
        hprintln!("novelty {}: {} instructions; inference + it = {}.{:02} x the inference", name, n, r / 100, r % 100);
    }

    // 3c. The deep ensemble (M = 5) as one PolicyNet, on the first 5 finite
    // golden inputs (the soft-float build needs 58 million instructions each).
    let mut counts = [0u32; 5];
    let finite = CASES.iter().filter(|c| c.1.is_some()).take(counts.len());
    for (c, (input, _)) in counts.iter_mut().zip(finite) {
        let x = input.map(f32::from_bits);
        let (_, ticks) = instructions(syst, || ensemble_infer(core::hint::black_box(&x)));
        *c = ticks * INSTRUCTIONS_PER_TICK;
    }
    let (ens, _, _) = spread(&mut counts);
    let x0 = CASES[0].0.map(f32::from_bits);
    let ens_stack = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(ensemble_infer(&x0));
    });
    let r = hundredths(ens, median);
    hprintln!(
        "ensemble (M = {}): median {} instructions = {}.{:02} x one inference; stack {} bytes; weights {} bytes of flash",
        ENSEMBLE_M,
        ens,
        r / 100,
        r % 100,
        ens_stack,
        ENSEMBLE_M * core::mem::size_of::<PaperNetwork>()
    );

    // 4. Stack used by one inference, scratch included (stack painting).
    let x = CASES[0].0.map(f32::from_bits);
    let used = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(infer(&x));
    });
    hprintln!("stack: {} bytes for one inference (scratch {} bytes inside)", used, Scratch::<256, 256>::SIZE_BYTES);

    // 5. Non-finite input is a typed error, never NaN.
    let nan_ok = infer(&[f32::NAN; 7]).is_err() && infer(&[f32::INFINITY; 7]).is_err();
    hprintln!("non-finite inputs rejected: {}", nan_ok);

    // 6. The fixed-point path: golden vectors bit for bit, instructions, stack.
    let mut qscratch = QScratch::new();
    let mut qfailures = 0u32;
    for (i, (input, want)) in QCASES.iter().enumerate() {
        let got = golden_words::fixed_prediction_words(&infer_fixed(&input.map(|w| w as i32), &mut qscratch));
        if got != *want {
            qfailures += 1;
            hprintln!("MISMATCH fixed golden case {}", i);
        }
    }
    hprintln!("fixed golden: {}/{} cases bit-exact", QCASES.len() as u32 - qfailures, QCASES.len());
    let (qmedian, qmin, qmax) = over_fixed_cases(syst, |x| {
        infer_fixed(x, &mut qscratch);
    });
    hprintln!(
        "fixed inference: median {} instructions (min {}, max {}) = {}.{:02} instructions/MAC",
        qmedian,
        qmin,
        qmax,
        hundredths(qmedian, macs) / 100,
        hundredths(qmedian, macs) % 100
    );
    // 6b. The integer novelty signals beside one integer inference.
    let (qcoreset, _, _) = over_fixed_cases(syst, |x| {
        let _ = qcoreset_distance(x);
    });
    let mut qcounts = [0u32; 64];
    let n = QCASES.len().min(qcounts.len());
    for (c, (input, _)) in qcounts.iter_mut().zip(QCASES.iter()) {
        infer_fixed(&input.map(|w| w as i32), &mut qscratch);
        let h = *qscratch.features();
        let (_, ticks) = instructions(syst, || qdensity_score(core::hint::black_box(&h)));
        *c = ticks * INSTRUCTIONS_PER_TICK;
    }
    let (qdensity, _, _) = spread(&mut qcounts[..n]);
    for (name, n) in
        [("coreset distance (2048 rows x 7)", qcoreset), ("feature density (16 x 256, 8 components)", qdensity)]
    {
        let r = hundredths(qmedian + n, qmedian);
        hprintln!(
            "integer novelty {}: {} instructions; integer inference + it = {}.{:02} x the integer inference",
            name,
            n,
            r / 100,
            r % 100
        );
    }
    let (qens, _, _) = over_fixed_cases(syst, |x| {
        let _ = qensemble_infer(x, &mut qscratch);
    });
    let xq = QCASES[0].0.map(|w| w as i32);
    let qens_stack = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(qensemble_own_scratch(&xq));
    });
    let r = hundredths(qens, qmedian);
    hprintln!(
        "integer ensemble (M = {}): median {} instructions = {}.{:02} x one integer inference; stack {} bytes (scratch inside); weights {} bytes of flash for five networks",
        ENSEMBLE_M,
        qens,
        r / 100,
        r % 100,
        qens_stack,
        ENSEMBLE_M * core::mem::size_of::<QPaperNetwork>()
    );
    let zq = [1000i16; 7];
    let mut acc = [0i32; 256];
    let hq = [1000i16; 256];
    let [_, ql2, ql, qm, qv] = QNET.layers();
    let (_, k1) = instructions(syst, || {
        kernel::dense_q(ql2.weights_output_major, ql2.biases, core::hint::black_box(&hq), &mut acc)
    });
    core::hint::black_box((&zq, &acc));
    let (i, a, b) = per_mac(k1, 256 * 256);
    hprintln!("fixed kernel 256x256 dense (i16 x i16 -> i32): {} instructions, {}.{:02}/MAC", i, a, b);
    let (_, k1p) = instructions(syst, || {
        kernel::dense_q_portable(ql2.weights_output_major, ql2.biases, core::hint::black_box(&hq), &mut acc)
    });
    let (i, a, b) = per_mac(k1p, 256 * 256);
    hprintln!("fixed kernel 256x256 portable loop (the reference): {} instructions, {}.{:02}/MAC", i, a, b);
    let mut hlogits = [0i32; 10];
    let mut hmeans = [0i32; 20];
    let mut hvars = [0i32; 20];
    let (_, kh) = instructions(syst, || {
        let h = core::hint::black_box(&hq);
        kernel::dense_q(ql.weights_output_major, ql.biases, h, &mut hlogits);
        kernel::dense_q(qm.weights_output_major, qm.biases, h, &mut hmeans);
        kernel::dense_q(qv.weights_output_major, qv.biases, h, &mut hvars);
    });
    core::hint::black_box((&hlogits, &hmeans, &hvars));
    let (i, a, b) = per_mac(kh, 256 * 50);
    hprintln!("fixed heads kernels (256x50): {} instructions, {}.{:02}/MAC", i, a, b);
    let kc = qemu_cortex_m::kernel_check::compare_random_layers(0x5EED_0016, 600);
    hprintln!(
        "fixed kernel vs portable: {}/{} random layers bit-exact ({} at the overflow bound, {} unaligned)",
        kc.layers - kc.mismatches,
        kc.layers,
        kc.extreme,
        kc.unaligned
    );
    let qx = QCASES[0].0.map(|w| w as i32);
    let qused = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(infer_fixed_own_scratch(&qx));
    });
    hprintln!(
        "fixed stack: {} bytes for one inference (scratch {} bytes inside)",
        qused,
        QScratch::<256, 256>::SIZE_BYTES
    );

    // 6b. Both inferences through a reference to the network (its address
    //     unknown to the compiler), scratch on the stack: the Rust baseline
    //     of the C API's calls (capi/firmware/run.sh compares them).
    let (by_ref, _, _) = over_finite_cases(syst, |x| {
        let _ = infer_by_ref(core::hint::black_box(&NET), x);
    });
    let (qby_ref, _, _) = over_fixed_cases(syst, |x| {
        infer_fixed_by_ref(core::hint::black_box(&QNET), x);
    });
    let by_ref_stack = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(infer_by_ref(core::hint::black_box(&NET), &x));
    });
    let qby_ref_stack = stack::measure(PAINT_BYTES, || {
        let _ = core::hint::black_box(infer_fixed_by_ref(core::hint::black_box(&QNET), &qx));
    });
    hprintln!("by reference: inference median {} instructions, stack {} bytes", by_ref, by_ref_stack);
    hprintln!("by reference: fixed inference median {} instructions, stack {} bytes", qby_ref, qby_ref_stack);

    // 7. Replay of the recorded drives (one per policy family) through the
    //    controller firmware: every command bit for bit, f32 and fixed point.
    let mut replay_failures = 0u32;
    for (name, ticks, failures) in [
        ("the paper's", REPLAY, replay_drive(&DRIVE_NET, &DRIVE_QNET, DRIVE_NET.safe_threshold(), REPLAY)),
        (
            "the speed-aware",
            SPEED_REPLAY,
            replay_drive(&SPEED_NET, &SPEED_QNET, SPEED_NET.safe_threshold(), SPEED_REPLAY),
        ),
    ] {
        hprintln!(
            "replay: {}/{} ticks of {} recorded drive give the host's commands bit for bit (f32, fixed-point network, integer tick)",
            ticks.len() as u32 - failures,
            ticks.len(),
            name
        );
        replay_failures += failures;
    }

    // 8. Worst case of a whole controller tick over 1200 inputs: once with a
    // gate that never switches (every valid frame runs the full learned path),
    // once with one that always does after the inference (network plus safe
    // controller).
    let never_switches = Gate::Explained { ln_threshold: 100.0, min_front_gap_m: -1.0 };
    let always_switches = Gate::Explained { ln_threshold: f32::NEG_INFINITY, min_front_gap_m: -1.0 };
    for (path, gate) in [("learned", never_switches), ("safe after inference", always_switches)] {
        for (name, w) in [
            ("f32", wcet(syst, &DRIVE_NET, gate)),
            ("fixed (f32 tick, integer network)", wcet(syst, &DRIVE_QNET, gate)),
            ("integer tick", wcet_integer(syst, &DRIVE_QNET, gate)),
        ] {
            hprintln!(
                "wcet {} ({}): tick with inference over {} valid frames: min {} max {} instructions (spread {}.{:02} %); max over all 1200 inputs incl. NaN/out-of-range/lost: {}; of which the network call alone: min {} max {} (spread {}.{:02} %)",
                name,
                path,
                w.ran,
                w.tick.lo,
                w.tick.hi,
                w.tick.spread() / 100,
                w.tick.spread() % 100,
                w.all_hi,
                w.infer.lo,
                w.infer.hi,
                w.infer.spread() / 100,
                w.infer.spread() % 100
            );
        }
    }
    // The integer network alone on the same valid frames (Q16.16 inputs),
    // and the heading controller alone on its MAP heading.
    let mut rng = SplitMix64(0x5EED);
    let mut qscratch = QScratch::new();
    let mut scratch = <QPaperNetwork as PolicyNet>::scratch();
    let (mut evaluate, mut heading) = (Span::EMPTY, Span::EMPTY);
    for i in 0..1200 {
        if let Some(f) = wcet_frame(&mut rng, i, 1200).filter(|f| f.validate().is_ok()) {
            let x = f.features().map(mdn_core::fixed::q16_from_f32);
            let (p, ticks) = instructions(syst, || DRIVE_QNET.evaluate(core::hint::black_box(&x), &mut qscratch));
            core::hint::black_box(p);
            evaluate.add(ticks * INSTRUCTIONS_PER_TICK);
            if let Ok(inference) = PolicyNet::infer(&DRIVE_QNET, &f.features(), &mut scratch) {
                let (w, ticks) = instructions(syst, || {
                    heading_controller(
                        core::hint::black_box(inference.heading),
                        core::hint::black_box(f.heading_dev_deg),
                    )
                });
                core::hint::black_box(w);
                heading.add(ticks * INSTRUCTIONS_PER_TICK);
            }
        }
    }
    hprintln!(
        "wcet fixed: integer evaluate alone over the same frames: min {} max {} (spread {}.{:02} %); heading controller alone: min {} max {}",
        evaluate.lo,
        evaluate.hi,
        evaluate.spread() / 100,
        evaluate.spread() % 100,
        heading.lo,
        heading.hi
    );

    // Signed blobs: RFC 8032, the golden networks and the density signed, the refusals.
    let signed_blobs = [
        signed_check::SignedBlob {
            name: "f32 golden network",
            signed: include_bytes!(concat!(env!("OUT_DIR"), "/signed_f32.blob")),
            tampered: include_bytes!(concat!(env!("OUT_DIR"), "/signed_f32_tampered.blob")),
        },
        signed_check::SignedBlob {
            name: "fixed-point golden network",
            signed: include_bytes!(concat!(env!("OUT_DIR"), "/signed_fixed.blob")),
            tampered: include_bytes!(concat!(env!("OUT_DIR"), "/signed_fixed_tampered.blob")),
        },
        signed_check::SignedBlob {
            name: "fixed-point feature density",
            signed: include_bytes!(concat!(env!("OUT_DIR"), "/signed_density.blob")),
            tampered: include_bytes!(concat!(env!("OUT_DIR"), "/signed_density_tampered.blob")),
        },
    ];
    let signed_failures =
        signed_check::run(&signed_blobs, PAINT_BYTES, &mut |f| instructions(syst, f).1 * INSTRUCTIONS_PER_TICK);

    if failures == 0
        && signed_failures == 0
        && qfailures == 0
        && kc.mismatches == 0
        && kf.mismatches == 0
        && replay_failures == 0
        && nan_ok
        && used <= 8192
        && qused <= 8192
    {
        hprintln!("qemu-cortex-m: PASS");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("qemu-cortex-m: FAIL");
        debug::exit(debug::EXIT_FAILURE);
    }
    // Semihosting exit does not return under QEMU; wait here if it ever does.
    loop {
        cortex_m::asm::wfi();
    }
}
