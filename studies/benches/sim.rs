//! The simulator's own speed (`cargo bench -p ualfd-studies --bench sim`):
//! one generated recording per traffic preset (its warm-up plus 1 500
//! frames), and the snapshots and animated GIF of a 60 s episode.
// criterion_group! defines an undocumented `pub fn benches`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use ualfd_controller::{Controller, Gate};
use ualfd_simulator::episode::{limit_ticks, run, Scene};
use ualfd_simulator::start::valid_starts;
use ualfd_simulator::traffic::{generate, TrafficPreset};
use ualfd_studies::plot::{episode_gif, episode_snapshots};

fn traffic(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate 1500 frames");
    g.sample_size(10);
    for preset in TrafficPreset::ALL {
        g.bench_function(preset.name(), |b| b.iter(|| generate(&preset.config(1, 1500))));
    }
    g.finish();
}

fn pictures(c: &mut Criterion) {
    // Safe Mode on dense traffic for 60 s, with the traffic kept.
    let rec = generate(&TrafficPreset::Us101Late.config(1, 1500));
    let (starts, _) = valid_starts(&rec, limit_ticks(60.0), 1);
    let start = *starts.first().expect("a valid start");
    let scene = Scene { rec: &rec, start, limit_s: 60.0, reactive: false, keep_traffic: true };
    let ep = run(&scene, &mut Controller::<mdn_core::Network<7, 4, 4, 1, 2>>::new(None, Gate::AlwaysSafe));
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path();
    let mut g = c.benchmark_group(format!("pictures of a {:.0} s episode", ep.steps.len() as f32 / 10.0));
    g.sample_size(10);
    g.bench_function("snapshots (PNG)", |b| {
        b.iter(|| episode_snapshots(&dir.join("s.png"), &ep.steps, &ep.traffic, "bench").expect("png"))
    });
    g.bench_function("animation (GIF)", |b| {
        b.iter(|| episode_gif(&dir.join("e.gif"), &ep.steps, &ep.traffic, "bench").expect("gif"))
    });
    g.finish();
}

criterion_group!(benches, traffic, pictures);
criterion_main!(benches);
