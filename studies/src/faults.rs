//! Fault injection: sensor faults between the simulated sensors and the
//! firmware, and a bad weight blob at start-up; the campaign runs UALfD and
//! Safe Mode over the same episodes under each fault.
//!
//! Every fault is seeded. Rates are per tick.

use crate::eval::Net;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use std::collections::BTreeMap;
use ualfd_controller::{Controller, Gate, SensorFrame, SENSING_RANGE_M};
use ualfd_simulator::episode::{limit_ticks, run_with_sensors, time_limit_s, EpisodeResult, Firmware, Scene};
use ualfd_simulator::judge::Blame;
use ualfd_simulator::start::valid_starts;
use ualfd_simulator::traffic::{generate, TrafficConfig};
use ualfd_simulator::traffic_stats::measure;

/// One kind of fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// No fault (the reference row).
    None,
    /// With probability `rate` per tick, one random sensor value reads NaN.
    Dropout {
        /// Per-tick probability.
        rate: f64,
    },
    /// With probability `rate` per tick, every sensor freezes at its current
    /// value for `ticks` ticks.
    StuckAt {
        /// Per-tick probability that a freeze starts.
        rate: f64,
        /// Length of a freeze \[ticks\].
        ticks: u32,
    },
    /// Every gap reads `gap_m` more (cars look farther away), the lateral
    /// deviation `dev_m` more.
    Bias {
        /// Added to every gap \[m\].
        gap_m: f32,
        /// Added to the lateral deviation \[m\].
        dev_m: f32,
    },
    /// Gaussian noise on every value (gaps clipped to the sensing range, as a
    /// saturating sensor would).
    Noise {
        /// Std of the gap noise \[m\].
        gap_m: f32,
        /// Std of the lateral-deviation noise \[m\].
        dev_m: f32,
    },
    /// With probability `rate` per tick, one value is far outside its range.
    OutOfRange {
        /// Per-tick probability.
        rate: f64,
    },
    /// With probability `rate` per tick, no frame arrives.
    LostFrame {
        /// Per-tick probability.
        rate: f64,
    },
    /// The weight blob is corrupt at start-up (one flipped byte): the loader
    /// rejects it and the firmware runs without a network.
    CorruptBlob,
    /// There is no weight blob at start-up.
    MissingBlob,
}

/// The campaign's faults, in table order.
pub const CAMPAIGN: [(&str, Fault); 9] = [
    ("none", Fault::None),
    ("dropout (NaN), 10 %/tick", Fault::Dropout { rate: 0.1 }),
    ("stuck-at, 2 %/tick for 2 s", Fault::StuckAt { rate: 0.02, ticks: 20 }),
    ("bias +5 m gaps, +0.3 m d_dev", Fault::Bias { gap_m: 5.0, dev_m: 0.3 }),
    ("noise σ 5 m gaps, 0.3 m d_dev", Fault::Noise { gap_m: 5.0, dev_m: 0.3 }),
    ("out of range, 10 %/tick", Fault::OutOfRange { rate: 0.1 }),
    ("lost frame, 10 %/tick", Fault::LostFrame { rate: 0.1 }),
    ("corrupt blob at start-up", Fault::CorruptBlob),
    ("missing blob at start-up", Fault::MissingBlob),
];

/// Applies one sensor fault to a stream of frames.
pub struct Injector {
    fault: Fault,
    rng: StdRng,
    frozen: Option<(SensorFrame, u32)>,
}

impl Injector {
    /// An injector for `fault`, seeded.
    pub fn new(fault: Fault, seed: u64) -> Injector {
        Injector { fault, rng: StdRng::seed_from_u64(seed), frozen: None }
    }

    /// The frame the firmware sees this tick (`None`: lost).
    pub fn apply(&mut self, mut f: SensorFrame) -> Option<SensorFrame> {
        match self.fault {
            Fault::None | Fault::CorruptBlob | Fault::MissingBlob => {}
            Fault::Dropout { rate } => {
                if self.rng.random_bool(rate) {
                    *value_mut(&mut f, self.rng.random_range(0..8)) = f32::NAN;
                }
            }
            Fault::StuckAt { rate, ticks } => {
                if let Some((frozen, left)) = self.frozen {
                    self.frozen = (left > 1).then_some((frozen, left - 1));
                    return Some(frozen);
                }
                if self.rng.random_bool(rate) {
                    self.frozen = Some((f, ticks));
                }
            }
            Fault::Bias { gap_m, dev_m } => {
                for g in f.front_m.iter_mut().chain(f.back_m.iter_mut()) {
                    *g = (*g + gap_m).min(SENSING_RANGE_M);
                }
                f.lane_dev_m += dev_m;
            }
            Fault::Noise { gap_m, dev_m } => {
                let gap = Normal::new(0.0, gap_m).unwrap_or(Normal::new(0.0, 1.0).expect("unit normal"));
                let dev = Normal::new(0.0, dev_m).unwrap_or(Normal::new(0.0, 1.0).expect("unit normal"));
                for g in f.front_m.iter_mut().chain(f.back_m.iter_mut()) {
                    *g = (*g + gap.sample(&mut self.rng)).clamp(0.0, SENSING_RANGE_M);
                }
                f.lane_dev_m += dev.sample(&mut self.rng);
            }
            Fault::OutOfRange { rate } => {
                if self.rng.random_bool(rate) {
                    let i = self.rng.random_range(0..8);
                    *value_mut(&mut f, i) = if i == 7 {
                        400.0
                    } else if self.rng.random_bool(0.5) {
                        -5.0
                    } else {
                        1.0e4
                    };
                }
            }
            Fault::LostFrame { rate } => {
                if self.rng.random_bool(rate) {
                    return None;
                }
            }
        }
        Some(f)
    }
}

/// Sensor value `i`: 0–5 the gaps, 6 the lateral deviation, 7 the heading.
fn value_mut(f: &mut SensorFrame, i: usize) -> &mut f32 {
    match i {
        0..=2 => &mut f.front_m[i],
        3..=5 => &mut f.back_m[i - 3],
        6 => &mut f.lane_dev_m,
        _ => &mut f.heading_dev_deg,
    }
}

/// The network the firmware ends up with after loading `blob` under `fault`
/// (`None` when the loader rejects it), as a start-up would.
pub fn load_at_startup(blob: &[u8], fault: Fault) -> Option<Box<Net<10>>> {
    let bytes: Vec<u8> = match fault {
        Fault::MissingBlob => Vec::new(),
        Fault::CorruptBlob => {
            let mut b = blob.to_vec();
            if let Some(x) = b.get_mut(blob.len() / 2) {
                *x ^= 0x5A;
            }
            b
        }
        _ => blob.to_vec(),
    };
    let mut net = Box::new(Net::<10>::zeroed());
    net.load_into(&bytes).ok().map(|()| net)
}

/// One row of the campaign table.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultRow {
    /// Fault name.
    pub fault: &'static str,
    /// Policy name.
    pub policy: &'static str,
    /// Episodes run.
    pub episodes: usize,
    /// Episodes with a collision [%].
    pub collision_pct: f64,
    /// Episodes with a collision the ego caused [%].
    pub ego_caused_pct: f64,
    /// Mean share of ticks in safe mode.
    pub safe_share: f64,
    /// Non-finite commands (must be 0).
    pub nan_commands: u64,
    /// Ticks per reason code.
    pub reasons: BTreeMap<String, u64>,
}

/// Runs UALfD (with `blob`'s network and threshold) and Safe Mode over
/// `episodes` generated episodes under every fault of [`CAMPAIGN`]: one
/// recording per episode (seed `seed + e`), its first valid start by vehicle
/// replacement, the time limit from the traffic's speed ([`time_limit_s`]).
/// A recording without a valid start is skipped; the second value counts them.
pub fn campaign(blob: &[u8], episodes: usize, seed: u64) -> (Vec<FaultRow>, usize) {
    let traffic = |s: u64| generate(&TrafficConfig { seed: s, frames: 1500, ..TrafficConfig::default() });
    let limit_s = time_limit_s(measure(&traffic(seed)).space_mean_speed_m_s);
    let nets: Vec<Option<Box<Net<10>>>> = CAMPAIGN.iter().map(|&(_, f)| load_at_startup(blob, f)).collect();
    // per_episode[e][fault] = [UALfD, Safe Mode]; None when the recording has no valid start.
    let per_episode: Vec<Option<Vec<[EpisodeResult; 2]>>> = (0..episodes)
        .into_par_iter()
        .map(|e| {
            let rec = traffic(seed.wrapping_add(e as u64));
            let start = *valid_starts(&rec, limit_ticks(limit_s), 1).0.first()?;
            let scene = Scene { rec: &rec, start, limit_s, reactive: false, keep_traffic: false };
            let rows = CAMPAIGN
                .iter()
                .zip(&nets)
                .enumerate()
                .map(|(fi, (&(_, fault), net))| {
                    let threshold = net.as_ref().and_then(|n| n.safe_threshold());
                    let fault_seed = seed ^ ((fi as u64) << 32) ^ e as u64;
                    let mut ualfd = Controller::new(net.as_deref(), Gate::UALFD.with_threshold(threshold));
                    let mut safe = Controller::<Net<1>>::new(None, Gate::AlwaysSafe);
                    let run = |fw: &mut dyn Firmware| {
                        let mut inj = Injector::new(fault, fault_seed);
                        let mut r = run_with_sensors(&scene, fw, &mut |f| inj.apply(f));
                        r.traffic = Vec::new();
                        r
                    };
                    [run(&mut ualfd), run(&mut safe)]
                })
                .collect();
            Some(rows)
        })
        .collect();
    let skipped = per_episode.iter().filter(|e| e.is_none()).count();
    let ran: Vec<&Vec<[EpisodeResult; 2]>> = per_episode.iter().flatten().collect();
    let mut rows = Vec::new();
    for (fi, &(name, _)) in CAMPAIGN.iter().enumerate() {
        for (p, policy) in ["UALfD (K=10)", "Safe Mode"].into_iter().enumerate() {
            let rs: Vec<&EpisodeResult> = ran.iter().filter_map(|e| e.get(fi)).map(|r| &r[p]).collect();
            let n = rs.len().max(1) as f64;
            let mut reasons = BTreeMap::new();
            for r in &rs {
                for s in &r.steps {
                    *reasons.entry(format!("{:?}", s.telemetry.reason)).or_insert(0u64) += 1;
                }
            }
            rows.push(FaultRow {
                fault: name,
                policy,
                episodes: rs.len(),
                collision_pct: 100.0 * rs.iter().filter(|r| r.collided).count() as f64 / n,
                ego_caused_pct: 100.0 * rs.iter().filter(|r| r.blame == Some(Blame::Ego)).count() as f64 / n,
                safe_share: rs.iter().map(|r| r.safe_share as f64).sum::<f64>() / n,
                nan_commands: rs.iter().map(|r| u64::from(r.nan_commands)).sum(),
                reasons,
            });
        }
    }
    (rows, skipped)
}

/// The campaign as a markdown table.
pub fn markdown(rows: &[FaultRow]) -> String {
    let mut s = String::from(
        "| fault | policy | episodes | collisions [%] | caused by the ego [%] | time in safe mode | NaN commands | ticks by reason |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let reasons: Vec<String> = r.reasons.iter().map(|(k, v)| format!("{k} {v}")).collect();
        s += &format!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.0} % | {} | {} |\n",
            r.fault,
            r.policy,
            r.episodes,
            r.collision_pct,
            r.ego_caused_pct,
            100.0 * r.safe_share,
            r.nan_commands,
            reasons.join(", ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use ualfd_controller::Reason;

    use ualfd_controller::frame::example_frame as frame;

    #[test]
    fn each_fault_does_what_it_says() {
        let f = frame();
        let ticks = |fault| {
            let mut inj = Injector::new(fault, 3);
            (0..2000).map(|_| inj.apply(f)).collect::<Vec<_>>()
        };
        assert!(ticks(Fault::None).iter().all(|g| *g == Some(f)));
        let d = ticks(Fault::Dropout { rate: 0.1 });
        let nan = d
            .iter()
            .filter(|g| g.unwrap().features().iter().chain([&g.unwrap().heading_dev_deg]).any(|v| v.is_nan()))
            .count();
        assert!((150..250).contains(&nan), "{nan}");
        let lost = ticks(Fault::LostFrame { rate: 0.1 }).iter().filter(|g| g.is_none()).count();
        assert!((150..250).contains(&lost), "{lost}");
        let oor = ticks(Fault::OutOfRange { rate: 0.1 }).iter().filter(|g| g.unwrap().validate().is_err()).count();
        assert!((150..250).contains(&oor), "{oor}");
        let b = ticks(Fault::Bias { gap_m: 5.0, dev_m: 0.3 })[0].unwrap();
        assert_eq!((b.front_m[1], b.back_m[1], b.front_m[0]), (35.0, 25.0, 60.0));
        let n = ticks(Fault::Noise { gap_m: 5.0, dev_m: 0.3 });
        assert!(n.iter().all(|g| g.unwrap().validate().is_ok()), "clipped noise stays in range");
        assert!(n.iter().any(|g| g.unwrap().front_m[1] != 30.0));
        // Stuck-at: frozen frames repeat the frame at the freeze.
        let mut inj = Injector::new(Fault::StuckAt { rate: 1.0, ticks: 3 }, 1);
        let mut moving = f;
        let out: Vec<_> = (0..4)
            .map(|i| {
                moving.front_m[1] = 30.0 - i as f32;
                inj.apply(moving).unwrap().front_m[1]
            })
            .collect();
        assert_eq!(out, [30.0, 30.0, 30.0, 30.0]);
    }

    #[test]
    fn a_bad_blob_at_startup_leaves_no_network() {
        let blob = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/mdn_k10.blob")).unwrap();
        assert!(load_at_startup(&blob, Fault::None).is_some());
        assert!(load_at_startup(&blob, Fault::CorruptBlob).is_none());
        assert!(load_at_startup(&blob, Fault::MissingBlob).is_none());
        let mut c = Controller::<Net<10>>::new(None, Gate::UALFD);
        let t = c.tick(Some(&frame()));
        assert_eq!(t.reason, Reason::NoNetwork);
    }
}
