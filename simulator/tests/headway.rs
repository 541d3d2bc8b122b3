//! The measurement behind the speed-aware expert's IDM time headway
//! (`ualfd_simulator::speed_expert::HEADWAY_S` = 0.9 s), committed so it can be rerun:
//!
//! ```sh
//! cargo test --release -p ualfd-studies --test headway -- --ignored --nocapture
//! ```
//!
//! On development traffic (`gen-us101-0750`, traffic seeds 1–3, 3 000
//! frames, 165 starts each), the expert at 0.9 s and at the generator's
//! 1.2 s and Safe Mode drive the same starts; the printout gives each one's
//! completion, collisions and restricted mean time to the goal (crashes
//! censor), and the paired time differences over starts all three completed,
//! with 95 % recording-bootstrap intervals.

use mdn_train::stats::{cluster_bootstrap, restricted_mean};
use ualfd_controller::{Controller, Gate};
use ualfd_simulator::episode::{limit_ticks, run, Scene};
use ualfd_simulator::speed_expert::{drive_with, limit_for, SpeedExpert};
use ualfd_simulator::start::{spread, valid_starts};
use ualfd_simulator::traffic::{generate, TrafficPreset};

/// One start's outcome: time to the goal (if reached), the time it ended, a collision.
type Outcome = (Option<f32>, f32, bool);

#[test]
#[ignore = "the headway measurement (about a minute in release); run with --ignored --nocapture"]
fn headway_measurement() {
    let (mut recordings, mut rows) = (Vec::new(), Vec::new());
    let mut horizon = 0.0f64;
    for seed in 1..=3u64 {
        let rec = generate(&TrafficPreset::Us101Early.config(seed, 3000));
        let limit_s = limit_for(&rec);
        horizon = f64::from(limit_s);
        let (valid, _) = valid_starts(&rec, limit_ticks(limit_s), 165);
        for (e, start) in spread(&valid, 165).iter().enumerate() {
            let expert = |h: f32| {
                let ep = drive_with(&rec, start, SpeedExpert::with_headway(seed ^ e as u64, h), limit_s);
                let end = ep.rows.len() as f32 * ualfd_controller::TICK_S;
                (ep.elapsed_s, end, ep.contact.is_some())
            };
            let scene = Scene { rec: &rec, start: *start, limit_s, reactive: false, keep_traffic: false };
            let safe = run(&scene, &mut Controller::<mdn_core::Network<7, 4, 4, 1, 2>>::new(None, Gate::AlwaysSafe));
            let safe: Outcome = (safe.elapsed_s, safe.steps.len() as f32 * ualfd_controller::TICK_S, safe.collided);
            rows.push([expert(0.9), expert(1.2), safe]);
            recordings.push(seed);
        }
    }
    let names = ["expert, headway 0.9 s", "expert, headway 1.2 s", "Safe Mode"];
    println!("{} starts on gen-us101-0750, traffic seeds 1-3\n", rows.len());
    println!("| who | completed | collisions | restricted mean time to goal [s] |\n|---|---|---|---|");
    for (i, name) in names.iter().enumerate() {
        let done = rows.iter().filter(|r| r[i].0.is_some()).count();
        let crashes = rows.iter().filter(|r| r[i].2).count();
        let items: Vec<(f64, bool)> =
            rows.iter().map(|r| (f64::from(r[i].0.unwrap_or(r[i].1)), r[i].0.is_some())).collect();
        println!("| {name} | {done} | {crashes} | {:.2} |", restricted_mean(&items, horizon));
    }
    let all: Vec<usize> = (0..rows.len()).filter(|&k| rows[k].iter().all(|o| o.0.is_some())).collect();
    println!("\nPaired over the {} starts all three completed (mean, 95 % recording-bootstrap interval):\n", all.len());
    for (a, b) in [(0, 2), (1, 2), (0, 1)] {
        let diff = |items: &[usize]| {
            let d: Vec<f64> = items
                .iter()
                .filter(|k| all.contains(k))
                .filter_map(|&k| Some(f64::from(rows[k][a].0? - rows[k][b].0?)))
                .collect();
            d.iter().sum::<f64>() / d.len().max(1) as f64
        };
        let (lo, hi) = cluster_bootstrap(&recordings, 2000, 7, diff);
        println!("- {} − {}: {:+.3} s ({lo:+.3}…{hi:+.3})", names[a], names[b], diff(&all));
    }
    assert!(all.len() * 10 >= rows.len() * 9, "fewer than 90 % of the starts completed by all three");
}
