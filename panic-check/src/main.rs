//! Panic freedom of mdn-core and of the controller tick, shown by the linker.
//!
//! This binary calls every public loading and evaluation function of
//! `mdn-core` — f32 and fixed point, typed and run-time sized — and
//! `Controller::tick` of the `no_std` controller (`ualfd-controller`) with an f32 and a
//! fixed-point policy and with each novelty signal (`WithNovelty`), and its integer
//! tick `QController::tick_input`, every gate, and
//! a frame, a faulty one or none, and every function the C API (`ualfd-capi`)
//! exports, with pointers to storage and outputs, on data the optimiser
//! cannot see through (`core::hint::black_box`). The panic handler
//! calls `mdn_core_reached_a_panic`, a symbol defined nowhere. With LTO the
//! compiler drops every panic path it can prove unreachable; if any panic
//! were still reachable from these calls, the handler would be referenced and
//! the link would fail with `undefined symbol: mdn_core_reached_a_panic`.
//!
//! `./run.sh` builds it (must link) and, as a negative control, builds it with
//! one deliberate out-of-bounds index (`--features negative-control`), which
//! must fail to link.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::panic::PanicInfo;
use cortex_m_rt::entry;
use mdn_core::fixed::blob::QSection;
use mdn_core::fixed::{QBlob, QPaperNetwork, QScratch};
use mdn_core::novelty::{
    Coreset, CoresetParts, FeatureDensity, FeatureDensityParts, QCoreset, QCoresetParts, QFeatureDensity,
    QFeatureDensityParts,
};
use mdn_core::{Blob, DynNetwork, DynPrediction, PaperNetwork, Scratch};
use ualfd_controller::fixed::{QController, QInput, QSensorFrame};
use ualfd_controller::frame::FrameFault;
use ualfd_controller::{Controller, Gate, SensorFrame, WithNovelty};

extern "C" {
    /// Defined nowhere: referencing it fails the link.
    fn mdn_core_reached_a_panic() -> !;
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    // SAFETY: never called — the point is that the link fails if this
    // handler is reachable at all.
    unsafe { mdn_core_reached_a_panic() }
}

static mut C_NET: ualfd_capi::ualfd_net_t = unsafe { core::mem::zeroed() };
static mut C_QNET: ualfd_capi::ualfd_qnet_t = unsafe { core::mem::zeroed() };
static mut C_DENSITY: ualfd_capi::ualfd_density_t = unsafe { core::mem::zeroed() };
static mut C_QDENSITY: ualfd_capi::ualfd_qdensity_t = unsafe { core::mem::zeroed() };
static mut C_NETS: [ualfd_capi::ualfd_net_t; 5] = unsafe { core::mem::zeroed() };
static mut C_QNETS: [ualfd_capi::ualfd_qnet_t; 5] = unsafe { core::mem::zeroed() };
static mut C_CTRL: ualfd_capi::ualfd_controller_t = unsafe { core::mem::zeroed() };
static mut C_QCTRL: ualfd_capi::ualfd_qcontroller_t = unsafe { core::mem::zeroed() };

/// Every function the C API exports but the two signed loaders (see below), on opaque pointers and values.
fn c_api(bytes: &[u8]) {
    use core::ptr::{addr_of, addr_of_mut};
    use ualfd_capi::*;
    let detail: *mut ualfd_error_t = black_box(core::ptr::null_mut());
    let x: [f32; 7] = black_box([0.0; 7]);
    let xq: [i32; 7] = black_box([0; 7]);
    let gate = black_box(ualfd_gate_t { kind: black_box(0), ln_threshold: -2.0, min_front_gap_m: 1.5 });
    let frame: ualfd_frame_t = black_box(unsafe { core::mem::zeroed() });
    let qframe: ualfd_qframe_t = black_box(unsafe { core::mem::zeroed() });
    // SAFETY: the pointers are to statics used only here, or null; the
    // lengths are the slices'.
    unsafe {
        let (net, qnet) = (black_box(addr_of_mut!(C_NET)), black_box(addr_of_mut!(C_QNET)));
        let (ctrl, qctrl) = (black_box(addr_of_mut!(C_CTRL)), black_box(addr_of_mut!(C_QCTRL)));
        black_box(ualfd_net_load(net, bytes.as_ptr(), bytes.len(), detail));
        black_box(ualfd_qnet_load(qnet, bytes.as_ptr(), bytes.len(), detail));
        // Not here: ualfd_net_load_signed and ualfd_qnet_load_signed (the
        // C API's `signed` feature, off in this build). Their Ed25519
        // verification (salty's, like every candidate crate's) hashes with
        // SHA-512 code that indexes slices by a runtime offset the compiler
        // cannot bound, so its panic paths stay in the binary
        // (docs/signed-blobs.md, "Panic freedom").
        let mut p: ualfd_prediction_t = core::mem::zeroed();
        black_box(ualfd_evaluate(net, x.as_ptr(), &mut p, detail));
        let mut q: ualfd_qprediction_t = core::mem::zeroed();
        black_box(ualfd_qevaluate(qnet, xq.as_ptr(), &mut q, detail));
        let mut info: ualfd_net_info_t = core::mem::zeroed();
        black_box(ualfd_net_info(net, &mut info, detail));
        black_box(ualfd_qnet_info(qnet, &mut info, detail));
        black_box(ualfd_controller_init(ctrl, net, black_box(addr_of!(gate)), detail));
        black_box(ualfd_qcontroller_init(qctrl, qnet, black_box(addr_of!(gate)), detail));
        let mut t: ualfd_telemetry_t = core::mem::zeroed();
        black_box(ualfd_controller_tick(ctrl, black_box(addr_of!(frame)), &mut t, detail));
        let mut qt: ualfd_qtelemetry_t = core::mem::zeroed();
        black_box(ualfd_qcontroller_tick(qctrl, black_box(addr_of!(qframe)), &mut qt, detail));
        let mut qf: ualfd_qframe_t = core::mem::zeroed();
        black_box(ualfd_qframe_from_frame(black_box(addr_of!(frame)), &mut qf, detail));
        black_box(ualfd_qcontroller_tick_faulty(qctrl, black_box(50), &mut qt, detail));
        black_box(ualfd_status_name(black_box(12)));
        let (density, qdensity) = (black_box(addr_of_mut!(C_DENSITY)), black_box(addr_of_mut!(C_QDENSITY)));
        let (nets, qnets) = (
            black_box(addr_of_mut!(C_NETS).cast::<ualfd_net_t>()),
            black_box(addr_of_mut!(C_QNETS).cast::<ualfd_qnet_t>()),
        );
        black_box(ualfd_density_load(density, bytes.as_ptr(), bytes.len(), detail));
        black_box(ualfd_qdensity_load(qdensity, bytes.as_ptr(), bytes.len(), detail));
        black_box(ualfd_ensemble_load(nets, black_box(5), bytes.as_ptr(), bytes.len(), detail));
        black_box(ualfd_qensemble_load(qnets, black_box(5), bytes.as_ptr(), bytes.len(), detail));
        black_box(ualfd_controller_init_density(ctrl, net, density, black_box(addr_of!(gate)), detail));
        black_box(ualfd_controller_tick(ctrl, black_box(addr_of!(frame)), &mut t, detail));
        black_box(ualfd_controller_init_ensemble(ctrl, nets, black_box(addr_of!(gate)), detail));
        black_box(ualfd_controller_tick(ctrl, black_box(addr_of!(frame)), &mut t, detail));
        black_box(ualfd_qcontroller_init_density(qctrl, qnet, qdensity, black_box(addr_of!(gate)), detail));
        black_box(ualfd_qcontroller_tick(qctrl, black_box(addr_of!(qframe)), &mut qt, detail));
        black_box(ualfd_qcontroller_init_ensemble(qctrl, qnets, black_box(addr_of!(gate)), detail));
        black_box(ualfd_qcontroller_tick(qctrl, black_box(addr_of!(qframe)), &mut qt, detail));
    }
}

static mut NET: PaperNetwork = PaperNetwork::zeroed();
static mut QNET: QPaperNetwork = QPaperNetwork::zeroed();
static BYTES: [u8; 4096] = [0; 4096];
static CORESET_PARTS: CoresetParts<7, 64> =
    CoresetParts { input_mean: [0.0; 7], input_std: [1.0; 7], rows_z: [[0.0; 7]; 64], rows: 64 };
static DENSITY_PARTS: FeatureDensityParts<256, 4, 2> = FeatureDensityParts {
    mean: [0.0; 256],
    basis: [[0.0; 256]; 4],
    centres: [[0.0; 4]; 2],
    precisions: [[1.0; 4]; 2],
    offsets: [0.0; 2],
    residual_precision: 1.0,
};

#[entry]
fn main() -> ! {
    // Opaque inputs: the optimiser must assume any bytes and any features.
    let bytes: &[u8] = black_box(BYTES.get(..black_box(4096)).unwrap_or(&[]));
    let x: [f32; 7] = black_box([0.0; 7]);
    let xq: [i32; 7] = black_box([0; 7]);
    // SAFETY: single-threaded entry point; the statics are only used here.
    let (net, qnet) = unsafe { (&mut *core::ptr::addr_of_mut!(NET), &mut *core::ptr::addr_of_mut!(QNET)) };

    let _ = black_box(Blob::parse(bytes).map(|b| b.values().count()));
    let _ = black_box(net.load_into(bytes));
    let mut scratch = Scratch::new();
    let _ = black_box(net.evaluate(&x, &mut scratch));
    let mut out = [0u8; 64];
    let _ = black_box(net.write_blob(black_box(&mut out)));

    let _ = black_box(QBlob::parse(bytes).map(|b| b.section(black_box(QSection::W1)).count()));
    let _ = black_box(qnet.load_into(bytes));
    let mut qscratch = QScratch::new();
    let _ = black_box(qnet.evaluate(&xq, &mut qscratch));
    if let Ok(e) = mdn_core::ensemble::EnsembleBlob::parse(bytes) {
        let _ = black_box(e.members().count());
        let _ = black_box(e.load_into(core::slice::from_mut(net)));
        let _ = black_box(e.load_into(core::slice::from_mut(qnet)));
    }

    // The novelty signals, built from parts the optimiser cannot see.
    let coreset = Coreset::from_parts(black_box(CORESET_PARTS.clone()));
    let density = FeatureDensity::from_parts(black_box(DENSITY_PARTS.clone()));
    if let (Ok(c), Ok(d)) = (&coreset, &density) {
        let _ = black_box(c.distance_sq(&x));
        let _ = black_box(d.score(scratch.features()));
    }
    let qcoreset = QCoreset::from_parts(black_box(QCoresetParts {
        input_offset: [0; 7],
        input_scale: [1; 7],
        input_shift: [4; 7],
        rows_z: [[0; 7]; 64],
        rows: 64,
    }));
    let qdensity = QFeatureDensity::from_parts(black_box(QFeatureDensityParts {
        mean: [0; 256],
        basis: [[0; 256]; 4],
        centres: [[0; 4]; 2],
        precisions: [[1; 4]; 2],
        offsets: [0; 2],
        residual_precision: 1,
    }));

    let values: [f32; 64] = black_box([0.0; 64]);
    if let Ok(blob) = Blob::parse(bytes) {
        if let Ok(dynet) = DynNetwork::new(blob.header(), &values) {
            let (mut s, mut outputs) = ([0.0f32; 64], [0.0f32; 64]);
            let outputs = outputs.get_mut(..black_box(26)).unwrap_or(&mut []);
            if let Ok(mut p) = DynPrediction::new(&dynet, outputs) {
                let _ = black_box(dynet.evaluate(x.get(..black_box(7)).unwrap_or(&[]), &mut s, &mut p));
            }
        }
    }

    // The controller: any gate, any frame values and counter, or no frame.
    let v: [f32; 13] = black_box([0.0; 13]);
    let frame = SensorFrame {
        front_m: [v[0], v[1], v[2]],
        back_m: [v[3], v[4], v[5]],
        lane_dev_m: v[6],
        heading_dev_deg: v[7],
        speed_front_m_s: black_box(Some(v[8])),
        speed_back_m_s: black_box(Some(v[9])),
        ego_speed_m_s: v[10],
        counter: black_box(0),
    };
    let frame = black_box(Some(&frame));
    let gates = [
        Gate::Explained { ln_threshold: v[11], min_front_gap_m: v[12] },
        Gate::Unexplained { ln_threshold: v[11], min_front_gap_m: v[12] },
        Gate::FrontGap { min_front_gap_m: v[12] },
        Gate::Novelty { ln_threshold: v[11], min_front_gap_m: v[12] },
        Gate::AlwaysSafe,
    ];
    let gate = black_box(gates.get(black_box(0)).copied().unwrap_or(Gate::AlwaysSafe));
    let mut controller = Controller::new(black_box(Some(&*net)), gate);
    let _ = black_box(controller.tick(frame));
    let _ = black_box(controller.tick(black_box(None)));
    if let (Ok(c), Ok(d)) = (&coreset, &density) {
        let by_coreset = WithNovelty { net: &*net, signal: c };
        let _ = black_box(Controller::new(black_box(Some(&by_coreset)), gate).tick(frame));
        let by_density = WithNovelty { net: &*net, signal: d };
        let _ = black_box(Controller::new(black_box(Some(&by_density)), gate).tick(frame));
    }
    let mut qcontroller = Controller::new(black_box(Some(&*qnet)), gate);
    let _ = black_box(qcontroller.tick(frame));
    let _ = black_box(qcontroller.tick(black_box(None)));
    let mut icontroller = QController::new(black_box(Some(&*qnet)), gate);
    if let Some(Ok(q)) = frame.map(QSensorFrame::from_frame) {
        let _ = black_box(icontroller.tick_input(black_box(QInput::Frame(&q))));
    }
    let _ = black_box(icontroller.tick_input(black_box(QInput::Faulty(FrameFault::NonFinite))));
    let _ = black_box(icontroller.tick_input(black_box(QInput::Lost)));
    if let Ok(c) = &qcoreset {
        let _ = black_box(c.distance_sq_q32(&xq));
        let by_coreset = WithNovelty { net: &*qnet, signal: c };
        if let Some(Ok(q)) = frame.map(QSensorFrame::from_frame) {
            let _ = black_box(QController::new(black_box(Some(&by_coreset)), gate).tick(Some(&q)));
        }
    }
    let _ = black_box(qdensity.score_q32(qscratch.features()));
    let by_density = WithNovelty { net: &*qnet, signal: &qdensity };
    if let Some(Ok(q)) = frame.map(QSensorFrame::from_frame) {
        let _ = black_box(QController::new(black_box(Some(&by_density)), gate).tick(Some(&q)));
    }

    c_api(bytes);

    #[cfg(feature = "negative-control")]
    {
        let i = black_box(5000usize);
        black_box(BYTES[i]);
    }
    loop {
        black_box(());
    }
}
