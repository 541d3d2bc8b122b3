//! The C API's novelty and ensemble entry points, called through their
//! exported functions as C calls them: loading a feature density and an
//! ensemble blob (f32 and fixed point), every refusal's status and detail,
//! and the controllers they set up, which must tick exactly as the Rust
//! controller with the same policy does over the committed replay's frames.
#![allow(unsafe_code)]

use mdn_core::ensemble;
use mdn_core::Network;
use std::mem::MaybeUninit;
use ualfd_capi::*;
use ualfd_controller::fixed::QController;
use ualfd_controller::{Controller, Ensemble, Gate, Mode, PolicyNet, WithNovelty};
use ualfd_test_vectors::replay::parse;
use ualfd_test_vectors::replay_words::{frame_of, integer_tick};

const BLOB: &[u8] = include_bytes!("../../models/mdn_k10.blob");
const QBLOB: &[u8] = include_bytes!("../../models/mdn_k10_fixed.blob");
const TEXT: &str = include_str!("../golden/replay.txt");
const DENSITY: &[u8] = include_bytes!("../../models/mdn_k10.density.blob");
const QDENSITY: &[u8] = include_bytes!("../../models/mdn_k10_fixed.density.blob");

/// A `'static` storage of type `T` (leaked: the controllers borrow it for
/// the rest of the test, as a C `static` would be).
fn storage<T>() -> *mut T {
    let layout = std::alloc::Layout::new::<T>();
    // SAFETY: every storage type has a non-zero size.
    let p = unsafe { std::alloc::alloc_zeroed(layout) }.cast::<T>();
    assert!(!p.is_null());
    p
}

fn frames() -> Vec<Option<ualfd_controller::SensorFrame>> {
    parse(TEXT).unwrap().iter().map(|t| t.frame.as_ref().map(frame_of)).collect()
}

fn c_frame(f: &ualfd_controller::SensorFrame) -> ualfd_frame_t {
    ualfd_frame_t {
        front_m: f.front_m,
        back_m: f.back_m,
        lane_dev_m: f.lane_dev_m,
        heading_dev_deg: f.heading_dev_deg,
        speed_front_m_s: f.speed_front_m_s.unwrap_or(0.0),
        speed_back_m_s: f.speed_back_m_s.unwrap_or(0.0),
        ego_speed_m_s: f.ego_speed_m_s,
        has_speed_front: f.speed_front_m_s.is_some().into(),
        has_speed_back: f.speed_back_m_s.is_some().into(),
        counter: f.counter,
    }
}

fn net() -> Box<Net> {
    let mut n = Box::new(Network::zeroed());
    n.load_into(BLOB).unwrap();
    n
}

/// Five members: the shipped network with its mean-head biases moved by
/// 0, 0.01, … (so that they disagree by a known amount).
fn member_blobs() -> Vec<Vec<u8>> {
    let base = net();
    (0..UALFD_ENSEMBLE_MEMBERS)
        .map(|i| {
            let mut p = Box::new(base.to_parts());
            for b in p.mean_b.as_flattened_mut() {
                *b += 0.01 * i as f32;
            }
            let m = Network::<7, 256, 256, 10, 2>::from_parts(*p).unwrap();
            let mut bytes = vec![0; m.blob_len().unwrap()];
            m.write_blob(&mut bytes).unwrap();
            bytes
        })
        .collect()
}

fn pack(members: &[Vec<u8>]) -> Vec<u8> {
    let refs: Vec<&[u8]> = members.iter().map(Vec::as_slice).collect();
    mdn_train::ensemble::pack(&refs).unwrap()
}

/// One C integer tick on `f` as a gateway would do it: converted to
/// Q16.16, or a faulty tick when the conversion refuses it.
///
/// # Safety
/// `qctrl` is an initialised integer controller.
unsafe fn c_qtick(qctrl: *mut ualfd_qcontroller_t, f: Option<&ualfd_controller::SensorFrame>) -> ualfd_qtelemetry_t {
    let mut out = MaybeUninit::<ualfd_qtelemetry_t>::zeroed();
    let mut q = MaybeUninit::<ualfd_qframe_t>::zeroed();
    // SAFETY: valid pointers and an initialised controller (the caller's promise).
    unsafe {
        let s = match f.map(c_frame) {
            None => ualfd_qcontroller_tick(qctrl, std::ptr::null(), out.as_mut_ptr(), std::ptr::null_mut()),
            Some(c) => match ualfd_qframe_from_frame(&c, q.as_mut_ptr(), std::ptr::null_mut()) {
                ualfd_status_t::UALFD_OK => {
                    ualfd_qcontroller_tick(qctrl, q.as_ptr(), out.as_mut_ptr(), std::ptr::null_mut())
                }
                fault => ualfd_qcontroller_tick_faulty(qctrl, fault as i32, out.as_mut_ptr(), std::ptr::null_mut()),
            },
        };
        assert_eq!(s, ualfd_status_t::UALFD_OK);
        out.assume_init()
    }
}

/// The replay's feature rows (valid frames only).
fn rows() -> Vec<[f32; 7]> {
    frames().iter().flatten().map(|f| f.features()).filter(|x| x.iter().all(|v| v.is_finite())).collect()
}

#[test]
fn a_density_controller_ticks_as_the_rust_one_and_its_gate_fires() {
    let n = net();
    // The shipped densities, written again without their thresholds (a NULL gate is then refused).
    let density = Box::new(Density::from_blob(DENSITY).unwrap().with_ln_threshold(None));
    let mut bytes = vec![0; density.blob_len().unwrap()];
    density.write_blob(n.meta().data_hash, "test", &mut bytes).unwrap();
    let qdensity = QDensity::from_blob(QDENSITY).unwrap().with_ln_threshold(None);
    let mut qbytes = vec![0; qdensity.blob_len().unwrap()];
    qdensity.write_blob(0, "test", &mut qbytes).unwrap();

    let (cnet, cdensity, cq, cqd) = (
        storage::<ualfd_net_t>(),
        storage::<ualfd_density_t>(),
        storage::<ualfd_qnet_t>(),
        storage::<ualfd_qdensity_t>(),
    );
    let mut e = MaybeUninit::<ualfd_error_t>::zeroed();
    // SAFETY: valid storages and blobs; single-threaded.
    unsafe {
        assert_eq!(ualfd_net_load(cnet, BLOB.as_ptr(), BLOB.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_qnet_load(cq, QBLOB.as_ptr(), QBLOB.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        // The wrong arithmetic's density: the other signal kind, and the storage stays not ready.
        let s = ualfd_density_load(cdensity, qbytes.as_ptr(), qbytes.len(), e.as_mut_ptr());
        assert_eq!((s, e.assume_init().found), (ualfd_status_t::UALFD_ERR_FIELD_SIGNAL_KIND, 4));
        let gate = ualfd_gate_t { kind: UALFD_GATE_NOVELTY, ln_threshold: 0.0, min_front_gap_m: 1.5 };
        let ctrl = storage::<ualfd_controller_t>();
        let s = ualfd_controller_init_density(ctrl, cnet, cdensity, &gate, e.as_mut_ptr());
        assert_eq!(s, ualfd_status_t::UALFD_ERR_NOT_READY);
        assert_eq!(ualfd_density_load(cdensity, bytes.as_ptr(), bytes.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_qdensity_load(cqd, qbytes.as_ptr(), qbytes.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        let s = ualfd_controller_init_density(ctrl, cnet, cdensity, std::ptr::null(), e.as_mut_ptr());
        assert_eq!(s, ualfd_status_t::UALFD_ERR_NULL_POINTER, "a novelty gate has no default threshold");
    }

    // The threshold at the 90th percentile of the replay's novelty: both modes occur.
    let policy = WithNovelty { net: &*n, signal: &*density };
    let mut scratch = <WithNovelty<&Net, &Density> as PolicyNet>::scratch();
    let mut ln: Vec<f32> =
        rows().iter().map(|x| policy.infer(x, &mut scratch).unwrap().novelty.unwrap().ln()).collect();
    ln.sort_by(f32::total_cmp);
    // The density blob carries its calibrated threshold: a NULL gate is then the novelty gate at it.
    let threshold = ln[ln.len() * 9 / 10];
    let rust_gate = Gate::Novelty { ln_threshold: threshold, min_front_gap_m: 1.5 };
    let calibrated = (*density).clone().with_ln_threshold(Some(threshold));
    let mut bytes = vec![0; calibrated.blob_len().unwrap()];
    calibrated.write_blob(n.meta().data_hash, "test", &mut bytes).unwrap();
    let qcalibrated = qdensity.clone().with_ln_threshold(Some(threshold));
    let mut qbytes = vec![0; qcalibrated.blob_len().unwrap()];
    qcalibrated.write_blob(0, "test", &mut qbytes).unwrap();
    let (ctrl, qctrl) = (storage::<ualfd_controller_t>(), storage::<ualfd_qcontroller_t>());
    // SAFETY: as above; the storages outlive the controllers.
    unsafe {
        assert_eq!(ualfd_density_load(cdensity, bytes.as_ptr(), bytes.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_qdensity_load(cqd, qbytes.as_ptr(), qbytes.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        let null = std::ptr::null();
        assert_eq!(
            ualfd_controller_init_density(ctrl, cnet, cdensity, null, std::ptr::null_mut()),
            ualfd_status_t::UALFD_OK
        );
        assert_eq!(
            ualfd_qcontroller_init_density(qctrl, cq, cqd, null, std::ptr::null_mut()),
            ualfd_status_t::UALFD_OK
        );
    }
    let mut q = Box::new(QNet::zeroed());
    q.load_into(QBLOB).unwrap();
    let qpolicy = WithNovelty { net: &*q, signal: &qdensity };
    let mut rust = Controller::new(Some(&policy), rust_gate);
    let mut qrust = QController::new(Some(&qpolicy), rust_gate);
    let (mut uncertain, mut learned) = (0, 0);
    for f in frames() {
        let mut out = MaybeUninit::<ualfd_telemetry_t>::zeroed();
        let cf = f.as_ref().map(c_frame);
        // SAFETY: initialised controllers, valid frames and outputs.
        let (t, qt) = unsafe {
            let fp = cf.as_ref().map_or(std::ptr::null(), |c| c as *const _);
            assert_eq!(
                ualfd_controller_tick(ctrl, fp, out.as_mut_ptr(), std::ptr::null_mut()),
                ualfd_status_t::UALFD_OK
            );
            (out.assume_init(), c_qtick(qctrl, f.as_ref()))
        };
        let r = rust.tick(f.as_ref());
        let qr = integer_tick(&mut qrust, f.as_ref());
        assert_eq!((t.v_m_s.to_bits(), t.w_deg_s.to_bits()), (r.command.v_m_s.to_bits(), r.command.w_deg_s.to_bits()));
        assert_eq!((t.mode, t.reason), (r.mode as u8, r.reason as u8));
        assert_eq!(
            (qt.v, qt.w, qt.mode, qt.reason),
            (qr.command.v_m_s, qr.command.w_deg_s, qr.mode as u8, qr.reason as u8)
        );
        uncertain += usize::from(t.reason == ualfd_reason_t::UALFD_REASON_UNCERTAIN as u8);
        learned += usize::from(t.mode == Mode::Learned as u8);
    }
    assert!(uncertain >= 5 && learned >= 20, "the gate fired in {uncertain} ticks, learned {learned}");
}

#[test]
fn an_ensemble_loads_whole_or_not_at_all_and_ticks_as_the_rust_one() {
    let members = member_blobs();
    let bytes = pack(&members);
    let nets = storage::<[ualfd_net_t; UALFD_ENSEMBLE_MEMBERS]>().cast::<ualfd_net_t>();
    let mut e = MaybeUninit::<ualfd_error_t>::zeroed();
    // SAFETY: `nets` is an array of UALFD_ENSEMBLE_MEMBERS storages; valid blobs.
    unsafe {
        let s = ualfd_ensemble_load(nets, 4, bytes.as_ptr(), bytes.len(), e.as_mut_ptr());
        let d = e.assume_init();
        assert_eq!((s, d.index, d.expected, d.found), (ualfd_status_t::UALFD_ERR_SHAPE_MISMATCH, 8, 4, 5));
        // A byte flipped inside member 3's payload, the container's CRC fixed: member 3's own CRC refuses it.
        let mut bad = bytes.clone();
        let at = bad.len() - 4 - members[4].len() - 100;
        bad[at] ^= 1;
        let n = bad.len() - 4;
        let crc = mdn_core::blob::checksum(&bad[..n]);
        bad[n..].copy_from_slice(&crc.to_le_bytes());
        let s = ualfd_ensemble_load(nets, 5, bad.as_ptr(), bad.len(), e.as_mut_ptr());
        assert_eq!((s, e.assume_init().member), (ualfd_status_t::UALFD_ERR_CHECKSUM_MISMATCH, 4));
        // Nothing was loaded: the controller refuses the members.
        let gate = ualfd_gate_t { kind: UALFD_GATE_EXPLAINED, ln_threshold: -6.0, min_front_gap_m: 1.5 };
        let ctrl = storage::<ualfd_controller_t>();
        assert_eq!(
            ualfd_controller_init_ensemble(ctrl, nets, &gate, std::ptr::null_mut()),
            ualfd_status_t::UALFD_ERR_NOT_READY
        );
        let dup = pack(&members[..1]);
        let s = ualfd_ensemble_load(nets, 5, dup.as_ptr(), dup.len(), e.as_mut_ptr());
        assert_eq!(s, ualfd_status_t::UALFD_ERR_SHAPE_MISMATCH);
        assert_eq!(ualfd_ensemble_load(nets, 5, bytes.as_ptr(), bytes.len(), e.as_mut_ptr()), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_controller_init_ensemble(ctrl, nets, &gate, std::ptr::null_mut()), ualfd_status_t::UALFD_OK);
        // An f32 ensemble is not a fixed-point one.
        let qnets = storage::<[ualfd_qnet_t; UALFD_ENSEMBLE_MEMBERS]>().cast::<ualfd_qnet_t>();
        let s = ualfd_qensemble_load(qnets, 5, bytes.as_ptr(), bytes.len(), e.as_mut_ptr());
        let d = e.assume_init();
        assert_eq!((s, d.found, d.member), (ualfd_status_t::UALFD_ERR_UNSUPPORTED_VERSION, 1, 1));
        let (qbytes, _) = mdn_train::ensemble::quantise(&bytes, None).unwrap();
        assert_eq!(
            ualfd_qensemble_load(qnets, 5, qbytes.as_ptr(), qbytes.len(), e.as_mut_ptr()),
            ualfd_status_t::UALFD_OK
        );
        let qctrl = storage::<ualfd_qcontroller_t>();
        assert_eq!(
            ualfd_qcontroller_init_ensemble(qctrl, qnets, &gate, std::ptr::null_mut()),
            ualfd_status_t::UALFD_OK
        );

        // The same ticks as the Rust controller over the members.
        let rust_nets: Vec<Box<Net>> = members
            .iter()
            .map(|m| {
                let mut n = Box::new(Network::zeroed());
                n.load_into(m).unwrap();
                n
            })
            .collect();
        let policy = Ensemble { members: core::array::from_fn::<_, 5, _>(|i| &*rust_nets[i]) };
        let rust_gate = Gate::Explained { ln_threshold: -6.0, min_front_gap_m: 1.5 };
        let mut rust = Controller::new(Some(&policy), rust_gate);
        let qrust_nets: Vec<Box<QNet>> = mdn_core::ensemble::EnsembleBlob::parse(&qbytes)
            .unwrap()
            .members()
            .map(|m| {
                let mut n = Box::new(QNet::zeroed());
                n.load_into(m).unwrap();
                n
            })
            .collect();
        let qpolicy = Ensemble { members: core::array::from_fn::<_, 5, _>(|i| &*qrust_nets[i]) };
        let mut qrust = QController::new(Some(&qpolicy), rust_gate);
        let mut explained_sum = 0.0f64;
        for f in frames() {
            let cf = f.as_ref().map(c_frame);
            let fp = cf.as_ref().map_or(std::ptr::null(), |c| c as *const _);
            let mut out = MaybeUninit::<ualfd_telemetry_t>::zeroed();
            assert_eq!(
                ualfd_controller_tick(ctrl, fp, out.as_mut_ptr(), std::ptr::null_mut()),
                ualfd_status_t::UALFD_OK
            );
            let t = out.assume_init();
            let r = rust.tick(f.as_ref());
            assert_eq!(
                (t.v_m_s.to_bits(), t.w_deg_s.to_bits(), t.mode, t.reason),
                (r.command.v_m_s.to_bits(), r.command.w_deg_s.to_bits(), r.mode as u8, r.reason as u8)
            );
            assert_eq!(t.explained.to_bits(), r.variances.map_or(0.0, |v| v[0]).to_bits());
            explained_sum += f64::from(t.explained);
            let qt = c_qtick(qctrl, f.as_ref());
            let qr = integer_tick(&mut qrust, f.as_ref());
            assert_eq!(
                (qt.v, qt.w, qt.mode, qt.reason),
                (qr.command.v_m_s, qr.command.w_deg_s, qr.mode as u8, qr.reason as u8)
            );
            assert_eq!(qt.explained, qr.variances.map_or(0, |v| v[0]));
        }
        // The members' means differ by 0.01 per output: a disagreement of about 2 · 0.01² · 2 = 4e-4 per tick.
        assert!(explained_sum > 0.0);
    }
    let _ = ensemble::MAX_MEMBERS;
}

#[test]
fn the_shipped_densities_gate_alike_in_both_arithmetics() {
    let d = Density::from_blob(DENSITY).unwrap();
    let q = QDensity::from_blob(QDENSITY).unwrap();
    let (t, tq) = (d.ln_threshold().unwrap(), q.ln_threshold().unwrap());
    // Each arithmetic's own p99, within a few hundredths of each other.
    assert!(t.is_finite() && (t - tq).abs() < 0.1, "{t} {tq}");
    let hash = mdn_core::novelty::blob::NoveltyBlob::parse(DENSITY).unwrap().header().data_hash;
    assert_eq!(hash, net().meta().data_hash);

    let (cnet, cq) = (storage::<ualfd_net_t>(), storage::<ualfd_qnet_t>());
    let (cd, cqd) = (storage::<ualfd_density_t>(), storage::<ualfd_qdensity_t>());
    let (ctrl, qctrl) = (storage::<ualfd_controller_t>(), storage::<ualfd_qcontroller_t>());
    let null = std::ptr::null_mut();
    // SAFETY: valid storages and blobs; the controllers' storages outlive them.
    unsafe {
        assert_eq!(ualfd_net_load(cnet, BLOB.as_ptr(), BLOB.len(), null), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_qnet_load(cq, QBLOB.as_ptr(), QBLOB.len(), null), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_density_load(cd, DENSITY.as_ptr(), DENSITY.len(), null), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_qdensity_load(cqd, QDENSITY.as_ptr(), QDENSITY.len(), null), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_controller_init_density(ctrl, cnet, cd, std::ptr::null(), null), ualfd_status_t::UALFD_OK);
        assert_eq!(ualfd_qcontroller_init_density(qctrl, cq, cqd, std::ptr::null(), null), ualfd_status_t::UALFD_OK);
    }
    let (mut same, mut all) = (0, 0);
    for f in frames() {
        let cf = f.as_ref().map(c_frame);
        let fp = cf.as_ref().map_or(std::ptr::null(), |c| c as *const _);
        let mut out = MaybeUninit::<ualfd_telemetry_t>::zeroed();
        // SAFETY: initialised controllers, valid frames and outputs.
        let (t, qt) = unsafe {
            assert_eq!(ualfd_controller_tick(ctrl, fp, out.as_mut_ptr(), null), ualfd_status_t::UALFD_OK);
            (out.assume_init(), c_qtick(qctrl, f.as_ref()))
        };
        same += usize::from(t.mode == qt.mode);
        all += 1;
    }
    // The replay's drive is in distribution: the arithmetics agree on (nearly) every tick.
    assert!(same * 100 >= all * 95, "the f32 and integer density gates agree in {same} of {all} ticks");
}
