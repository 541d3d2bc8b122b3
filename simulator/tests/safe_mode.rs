//! The evaluation's validity on every traffic source: from valid starts the
//! rule-based Safe Mode never collides at the first tick and never commands
//! a non-finite value, on each built-in preset and on an NGSIM-format file,
//! with the non-reactive and the reactive replay. Whom the judge blames is
//! not asserted here: Safe Mode's blame is a measured figure of the study,
//! and the judge's rules are pinned by `tests/blame_scenarios.rs`.

use ualfd_controller::{Controller, Gate};
use ualfd_simulator::episode::{limit_ticks, run, time_limit_s, Scene};
use ualfd_simulator::ngsim::{write_csv, Recording};
use ualfd_simulator::start::{spread, valid_starts};
use ualfd_simulator::traffic::{generate, TrafficPreset};
use ualfd_simulator::traffic_stats::measure;

type Net = mdn_core::Network<7, 4, 4, 1, 2>;

/// Safe Mode from `n` valid starts of `rec`, both replay modes: (episodes, collisions).
fn safe_mode_on(rec: &Recording, n: usize, what: &str) -> (usize, usize) {
    let limit_s = time_limit_s(measure(rec).space_mean_speed_m_s);
    let (valid, report) = valid_starts(rec, limit_ticks(limit_s), n);
    assert!(!valid.is_empty(), "{what}: no valid start ({})", report.summary());
    let starts = spread(&valid, n);
    let mut collisions = 0;
    for reactive in [false, true] {
        for &start in &starts {
            let scene = Scene { rec, start, limit_s, reactive, keep_traffic: false };
            let r = run(&scene, &mut Controller::<Net>::new(None, Gate::AlwaysSafe));
            assert_ne!(r.collision_tick, Some(0), "{what}: collision at the first tick from {start:?}");
            assert_eq!(r.nan_commands, 0);
            collisions += usize::from(r.collided);
        }
    }
    (2 * starts.len(), collisions)
}

#[test]
fn safe_mode_starts_cleanly_on_any_preset() {
    for preset in TrafficPreset::ALL {
        for seed in [3, 4] {
            let rec = generate(&preset.config(seed, 1500));
            let (episodes, _) = safe_mode_on(&rec, 6, &format!("{preset} seed {seed}"));
            assert!(episodes >= 12, "{preset}: {episodes} episodes");
        }
    }
}

#[test]
fn safe_mode_starts_cleanly_on_an_ngsim_file() {
    // Dense US-101-like traffic written in the NGSIM CSV layout and read back.
    let rec = generate(&TrafficPreset::Us101Late.config(7, 1500));
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("us101.csv");
    write_csv(std::io::BufWriter::new(std::fs::File::create(&path).unwrap()), rec.records()).unwrap();
    let back = Recording::from_reader(std::io::BufReader::new(std::fs::File::open(&path).unwrap())).unwrap();
    assert_eq!(back.len(), rec.len());
    safe_mode_on(&back, 8, "NGSIM file");
}
