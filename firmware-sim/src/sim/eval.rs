//! The paper's driving evaluation: every policy on the same episodes, at
//! 100 % and 80 % density, and the metrics of Tables 3–4.

use crate::firmware::{Controller, Gate};
use crate::sim::episode::{clear_start, run, thin, EpisodeResult, Firmware};
use crate::sim::ngsim::Recording;
use crate::sim::traffic::{generate, TrafficConfig};
use crate::sim::world::Blame;
use mdn_core::Network;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use trainer::study::metrics::auroc;

/// The paper's driving network sizes.
pub type Net<const K: usize> = Network<7, 256, 256, K, 2>;

/// Index of the MDN (K = 10) policy in [`POLICIES`].
pub const MDN_K10: usize = 2;

/// The six policies of the paper's tables, in their order.
pub const POLICIES: [&str; 6] = ["UALfD (K=10)", "UALfD2 (K=10)", "MDN (K=10)", "MDN (K=1)", "RegNet", "Safe Mode"];

/// The three trained networks the policies use.
pub struct Models {
    /// MDN K = 10 (UALfD, UALfD2, MDN K = 10).
    pub mdn10: Box<Net<10>>,
    /// Density network (MDN K = 1).
    pub mdn1: Box<Net<1>>,
    /// RegNet (stored as K = 1).
    pub regnet: Box<Net<1>>,
}

impl Models {
    /// The firmware for policy `i` of [`POLICIES`]. UALfD's threshold comes
    /// from the blob when it has a calibrated one.
    pub fn firmware(&self, i: usize) -> Box<dyn Firmware + '_> {
        let t = self.mdn10.safe_threshold;
        match i {
            0 => Box::new(Controller::new(Some(&*self.mdn10), Gate::UALFD.with_threshold(t))),
            1 => Box::new(Controller::new(Some(&*self.mdn10), Gate::UALFD2)),
            2 => Box::new(Controller::new(Some(&*self.mdn10), Gate::FRONT_GAP)),
            3 => Box::new(Controller::new(Some(&*self.mdn1), Gate::FRONT_GAP)),
            4 => Box::new(Controller::new(Some(&*self.regnet), Gate::FRONT_GAP)),
            _ => Box::new(Controller::<Net<1>>::new(None, Gate::AlwaysSafe)),
        }
    }
}

/// Where the episodes' traffic comes from.
pub enum Traffic<'a> {
    /// The built-in generator, one seed per episode.
    Generated(TrafficConfig),
    /// NGSIM recordings; episodes start at times spread over them.
    Recorded(&'a [Recording]),
}

/// One policy's averages over the episodes of one density.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Policy name.
    pub policy: &'static str,
    /// Episodes run.
    pub episodes: usize,
    /// Share of episodes with a collision [%].
    pub collision_pct: f64,
    /// Share of episodes with a collision the ego caused [%] (the rest were
    /// replayed cars driving into it; see [`crate::sim::world::blame`]).
    pub ego_caused_pct: f64,
    /// Mean of the per-episode minimum distance to cars [m].
    pub min_distance_m: f64,
    /// Mean lateral deviation from the lane centre [mm].
    pub lane_dev_mm: f64,
    /// Mean |heading| relative to the road [deg].
    pub lane_dev_deg: f64,
    /// Mean time to the goal over episodes that reached it [s].
    pub elapsed_s: f64,
    /// Mean number of lane changes.
    pub lane_changes: f64,
    /// Mean share of ticks in safe mode.
    pub safe_share: f64,
    /// Commands that were not finite (must be 0).
    pub nan_commands: u64,
}

fn summarise(policy: &'static str, rs: &[EpisodeResult]) -> Row {
    let n = rs.len().max(1) as f64;
    let mean = |f: &dyn Fn(&EpisodeResult) -> f64| rs.iter().map(f).sum::<f64>() / n;
    let reached: Vec<f64> = rs.iter().filter_map(|r| r.elapsed_s.map(f64::from)).collect();
    Row {
        policy,
        episodes: rs.len(),
        collision_pct: 100.0 * rs.iter().filter(|r| r.collided).count() as f64 / n,
        ego_caused_pct: 100.0 * rs.iter().filter(|r| r.blame == Some(Blame::Ego)).count() as f64 / n,
        min_distance_m: mean(&|r| r.min_distance_m as f64),
        lane_dev_mm: mean(&|r| r.lane_dev_mm as f64),
        lane_dev_deg: mean(&|r| r.lane_dev_deg as f64),
        elapsed_s: if reached.is_empty() { f64::NAN } else { reached.iter().sum::<f64>() / reached.len() as f64 },
        lane_changes: mean(&|r| r.lane_changes as f64),
        safe_share: mean(&|r| r.safe_share as f64),
        nan_commands: rs.iter().map(|r| u64::from(r.nan_commands)).sum(),
    }
}

/// Ticks before a collision that count as its warning period (1 s).
pub const WARNING_TICKS: usize = 10;

/// Does a variance rise before a collision? Over the ticks of the MDN
/// (K = 10) policy, whose gate ignores the variances: the AUROC of each
/// variance for telling the last [`WARNING_TICKS`] ticks before a collision
/// from the ticks of episodes without one (0.5 is chance). The paper's claim
/// is that the explained variance is high where the policy is about to fail.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionWarning {
    /// Collisions of the MDN (K = 10) policy.
    pub collisions: usize,
    /// Ticks in the warning periods.
    pub positive_ticks: usize,
    /// Ticks of episodes without a collision.
    pub negative_ticks: usize,
    /// AUROC of the explained, unexplained and total variance.
    pub auroc: [f64; 3],
}

fn collision_warning(rs: &[EpisodeResult]) -> CollisionWarning {
    let mut scores: [Vec<f64>; 3] = Default::default();
    let mut positive = Vec::new();
    for r in rs {
        let n = r.steps.len();
        for (i, step) in r.steps.iter().enumerate() {
            let Some(v) = step.telemetry.variances else { continue };
            let label = match r.collided {
                true if i + WARNING_TICKS >= n => true,
                true => continue,
                false => false,
            };
            positive.push(label);
            for (s, v) in scores.iter_mut().zip(v) {
                s.push(f64::from(v));
            }
        }
    }
    let positive_ticks = positive.iter().filter(|&&p| p).count();
    CollisionWarning {
        collisions: rs.iter().filter(|r| r.collided).count(),
        positive_ticks,
        negative_ticks: positive.len() - positive_ticks,
        auroc: scores.map(|s| auroc(&s, &positive)),
    }
}

/// Results of one density: a row per policy, and one episode of every
/// policy kept whole for the figures.
pub struct DensityResult {
    /// Share of vehicles kept.
    pub density: f64,
    /// One row per policy.
    pub rows: Vec<Row>,
    /// How well the variances warn of the MDN (K = 10) policy's collisions.
    pub warning: CollisionWarning,
    /// The first episode of every policy, every tick.
    pub sample: Vec<EpisodeResult>,
}

/// Runs every policy on `episodes` episodes at each density, episodes in
/// parallel; the same traffic and start frame for every policy. `bar`
/// advances once per finished episode.
pub fn evaluate(
    models: &Models,
    traffic: &Traffic<'_>,
    episodes: usize,
    densities: &[f64],
    seed: u64,
    bar: &indicatif::ProgressBar,
) -> Vec<DensityResult> {
    // results[episode][density][policy]
    let results: Vec<Vec<Vec<EpisodeResult>>> = (0..episodes)
        .into_par_iter()
        .map(|e| {
            let mut rng = StdRng::seed_from_u64(seed ^ (e as u64).wrapping_mul(0x9E37_79B9));
            let base = match traffic {
                Traffic::Generated(cfg) => generate(&TrafficConfig { seed: seed.wrapping_add(e as u64), ..*cfg }),
                Traffic::Recorded(recs) => recs[e % recs.len()].clone(),
            };
            let (first, last) = base.frame_range().unwrap_or((0, 0));
            let start = match traffic {
                Traffic::Generated(_) => rng.random_range(first..=last.saturating_sub(400).max(first)),
                // Spread over the recording.
                Traffic::Recorded(recs) => {
                    let span = last.saturating_sub(400).saturating_sub(first);
                    first + (span as u64 * (e / recs.len()) as u64 / (episodes / recs.len()).max(1) as u64) as u32
                }
            };
            let per_density = densities
                .iter()
                .map(|&d| {
                    let rec = if d < 1.0 { thin(&base, d, seed.wrapping_add(e as u64)) } else { base.clone() };
                    let start = clear_start(&rec, start).unwrap_or(start);
                    (0..POLICIES.len()).map(|p| run(&rec, start, &mut *models.firmware(p), 40.0)).collect()
                })
                .collect();
            bar.inc(1);
            per_density
        })
        .collect();
    densities
        .iter()
        .enumerate()
        .map(|(di, &density)| DensityResult {
            density,
            rows: POLICIES
                .iter()
                .enumerate()
                .map(|(p, name)| summarise(name, &results.iter().map(|r| r[di][p].clone()).collect::<Vec<_>>()))
                .collect(),
            warning: collision_warning(&results.iter().map(|r| r[di][MDN_K10].clone()).collect::<Vec<_>>()),
            sample: results.first().map(|r| r[di].clone()).unwrap_or_default(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::firmware::{Command, Mode, Reason, Telemetry};
    use crate::sim::episode::Step;
    use crate::sim::world::Ego;

    /// An episode of `n` ticks whose explained variance is `v(i)` at tick `i`.
    fn episode(n: usize, collided: bool, v: impl Fn(usize) -> f32) -> EpisodeResult {
        let steps = (0..n)
            .map(|i| Step {
                frame: None,
                ego: Ego::at_start(),
                telemetry: Telemetry {
                    mode: Mode::Learned,
                    reason: Reason::Confident,
                    variances: Some([v(i), 1e-6, v(i) + 1e-6]),
                    command: Command { v_m_s: 25.0, w_deg_s: 0.0 },
                },
            })
            .collect();
        EpisodeResult {
            collided,
            blame: None,
            elapsed_s: None,
            min_distance_m: 0.0,
            lane_dev_mm: 0.0,
            lane_dev_deg: 0.0,
            lane_changes: 0,
            safe_share: 0.0,
            nan_commands: 0,
            steps,
        }
    }

    #[test]
    fn the_warning_auroc_scores_the_last_second_before_a_collision() {
        // The variance rises over the last second before the collision: a perfect warning.
        let crash = episode(50, true, |i| if i >= 40 { 0.5 } else { 0.01 });
        let calm = episode(50, false, |_| 0.01);
        let w = collision_warning(&[crash.clone(), calm.clone()]);
        assert_eq!((w.collisions, w.positive_ticks, w.negative_ticks), (1, WARNING_TICKS, 50));
        assert_eq!(w.auroc[0], 1.0);
        assert_eq!(w.auroc[1], 0.5, "the unexplained variance is constant: chance");
        // High variance everywhere but before the collision: worse than chance.
        let misleading = episode(50, false, |_| 0.9);
        assert_eq!(collision_warning(&[crash, misleading]).auroc[0], 0.0);
        // No collision at all: chance, not a division by zero.
        assert_eq!(collision_warning(&[calm]).auroc, [0.5; 3]);
    }
}
