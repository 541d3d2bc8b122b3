//! Training behaviour, export and the cross-check with mdn-core.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use mdn_core::{Blob, DynNetwork, DynPrediction};
use mdn_train::data::Dataset;
use mdn_train::export::{from_blob, to_blob};
use mdn_train::loss::row_mixture;
use mdn_train::model::{forward, Arch, Head, Workspace};
use mdn_train::train::{
    check_converged, evaluate_loss, train, validation_split, Diverged, TrainConfig, DIVERGED_FACTOR,
};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// y = ±g(x), g(x) = 1 + x, each branch with probability ½, x ∈ [−1, 1].
fn bimodal(n: usize, seed: u64) -> Dataset {
    let mut rng = StdRng::seed_from_u64(seed);
    let x = DMatrix::from_fn(n, 1, |_, _| rng.random_range(-1.0f32..1.0));
    let y = DMatrix::from_fn(n, 1, |r, _| {
        let g = 1.0 + x[(r, 0)];
        if rng.random_bool(0.5) {
            g
        } else {
            -g
        }
    });
    Dataset { input_names: vec!["x".into()], output_names: vec!["y".into()], x, y, hash: 42, groups: Vec::new() }
}

fn config(epochs: usize) -> TrainConfig {
    TrainConfig { epochs, batch: 64, lr: 3e-3, weight_decay: 1e-8, patience: None, seed: 3, ..TrainConfig::default() }
}

fn mixture(k: usize, d: usize) -> Head {
    Head::Mixture { k, d, sigma_max: 5.0, epsilon: None }
}

#[test]
fn mdn_finds_both_branches_and_beats_the_density_network() {
    let data = bimodal(2000, 1);
    let test = bimodal(500, 2);
    let arch = |k| Arch { input: 1, hidden: [32, 32], head: mixture(k, 1) };
    let mdn = train(arch(5), &data, &config(60));
    let single = train(arch(1), &data, &config(60));
    // Test NLL on fresh data (normalised with each model's own statistics).
    let nll = |t: &mdn_train::train::Trained| {
        let x =
            DMatrix::from_fn(test.x.nrows(), 1, |r, c| (test.x[(r, c)] - t.input_norm.mean[c]) / t.input_norm.std[c]);
        let rows: Vec<usize> = (0..x.nrows()).collect();
        evaluate_loss(&t.arch, &t.params, &x, &test.y, &rows)
    };
    let (nll_mdn, nll_single) = (nll(&mdn), nll(&single));
    assert!(nll_mdn < nll_single - 0.3, "MDN NLL {nll_mdn:.3} should be clearly below K = 1's {nll_single:.3}");
    // At x = 0.5 the branches are ±1.5: the two heaviest components sit there.
    let mut ws = Workspace::new(&mdn.arch, 1);
    ws.x[(0, 0)] = (0.5 - mdn.input_norm.mean[0]) / mdn.input_norm.std[0];
    forward(&mdn.params, &mut ws);
    let m = row_mixture(&ws.out, 0, 5, 1, 5.0);
    let mut order: Vec<usize> = (0..5).collect();
    order.sort_by(|&a, &b| m.weights[b].total_cmp(&m.weights[a]));
    let mut top: Vec<f64> = order[..2].iter().map(|&k| m.means[k]).collect();
    top.sort_by(f64::total_cmp);
    assert!((top[0] + 1.5).abs() < 0.2 && (top[1] - 1.5).abs() < 0.2, "branch means {top:?}, weights {:?}", m.weights);
    assert!(m.weights[order[0]] > 0.3 && m.weights[order[1]] > 0.3);
}

#[test]
fn same_seed_same_blob_bytes() {
    let data = bimodal(300, 5);
    let arch = Arch { input: 1, hidden: [8, 8], head: mixture(3, 1) };
    let a = to_blob(&train(arch, &data, &config(3)), "t", None).unwrap();
    let b = to_blob(&train(arch, &data, &config(3)), "t", None).unwrap();
    assert_eq!(a, b);
    let c = to_blob(&train(arch, &data, &TrainConfig { seed: 4, ..config(3) }), "t", None).unwrap();
    assert_ne!(a, c, "another seed must give other weights");
}

/// The trainer's forward pass and mdn-core's on the exported blob agree.
fn cross_check(head: Head, normalise_outputs: bool) {
    let mut rng = StdRng::seed_from_u64(9);
    let n = 400;
    let x = DMatrix::from_fn(n, 3, |_, c| rng.random_range(-5.0f32..5.0) * (c + 1) as f32 + 10.0);
    let d = head.outputs();
    let y = DMatrix::from_fn(n, d, |r, c| (x[(r, 0)] * 0.2).sin() * 3.0 + c as f32 * 20.0);
    let data = Dataset { input_names: vec![], output_names: vec![], x, y, hash: 1, groups: Vec::new() };
    let arch = Arch { input: 3, hidden: [24, 20], head };
    let t = train(arch, &data, &TrainConfig { normalise_outputs, ..config(5) });
    let bytes = to_blob(&t, "cross-check", Some(-2.0)).unwrap();
    let blob = Blob::parse(&bytes).unwrap();
    assert_eq!(blob.header().safe_threshold, Some(-2.0));
    let values: Vec<f32> = blob.values().collect();
    let net = DynNetwork::new(blob.header(), &values).unwrap();
    let (k, sigma_max) = match head {
        Head::Mixture { k, sigma_max, .. } => (k, sigma_max),
        Head::Linear { .. } => (1, 5.0),
    };
    let mut ws = Workspace::new(&arch, n);
    for r in 0..n {
        for c in 0..3 {
            ws.x[(r, c)] = (data.x[(r, c)] - t.input_norm.mean[c]) / t.input_norm.std[c];
        }
    }
    forward(&t.params, &mut ws);
    let mut scratch = vec![0.0; net.scratch_len()];
    let mut outputs = vec![0.0; net.output_len()];
    let close = |a: f32, b: f64, what: &str| {
        assert!((a as f64 - b).abs() <= 1e-4 * b.abs().max(1e-2), "{what}: mdn-core {a} vs trainer {b}");
    };
    for r in 0..n {
        let input: Vec<f32> = (0..3).map(|c| data.x[(r, c)]).collect();
        let mut out = DynPrediction::new(&net, &mut outputs).unwrap();
        net.evaluate(&input, &mut scratch, &mut out).unwrap();
        let DynPrediction { weights: w, means: mu, variances: var, mean, explained: ex, unexplained: un } = out;
        let (om, os) = (&t.output_norm.mean, &t.output_norm.std);
        match head {
            Head::Linear { .. } => {
                for c in 0..d {
                    close(mean[c], ws.out[(r, c)] as f64 * os[c] as f64 + om[c] as f64, "RegNet mean");
                }
            }
            Head::Mixture { .. } => {
                let m = row_mixture(&ws.out, r, k, d, sigma_max);
                for kk in 0..k {
                    close(w[kk], m.weights[kk], "pi");
                    for c in 0..d {
                        let i = kk * d + c;
                        close(mu[i], m.means[i] * os[c] as f64 + om[c] as f64, "mu");
                        close(var[i], m.variances[i] * (os[c] as f64).powi(2), "variance");
                    }
                }
                for c in 0..d {
                    let (o, s) = (om[c] as f64, os[c] as f64);
                    let mix_mean: f64 = (0..k).map(|kk| m.weights[kk] * (m.means[kk * d + c] * s + o)).sum();
                    let explained: f64 =
                        (0..k).map(|kk| m.weights[kk] * ((m.means[kk * d + c] * s + o) - mix_mean).powi(2)).sum();
                    let unexplained: f64 = (0..k).map(|kk| m.weights[kk] * m.variances[kk * d + c] * s * s).sum();
                    close(mean[c], mix_mean, "mean");
                    close(un[c], unexplained, "unexplained");
                    // Explained variance is a difference of nearby numbers: compare on the total's scale.
                    assert!(
                        (ex[c] as f64 - explained).abs() <= 1e-4 * (explained + unexplained),
                        "explained: mdn-core {} vs trainer {explained}",
                        ex[c]
                    );
                }
            }
        }
    }
    // And the import is the inverse of the export.
    let back = from_blob(&bytes).unwrap();
    assert_eq!(back.arch.head.outputs(), d);
    assert_eq!(back.params, t.params);
    assert_eq!(back.input_norm, t.input_norm);
    assert_eq!(back.output_norm, t.output_norm);
}

#[test]
fn trainer_and_mdn_core_agree_on_an_mdn() {
    cross_check(mixture(4, 2), false);
    cross_check(mixture(4, 2), true);
}

#[test]
fn trainer_and_mdn_core_agree_on_a_density_network_and_a_regnet() {
    cross_check(mixture(1, 1), true);
    cross_check(Head::Linear { d: 2 }, false);
}

#[test]
fn early_stopping_keeps_the_best_epoch() {
    let data = bimodal(400, 8);
    let arch = Arch { input: 1, hidden: [16, 16], head: mixture(2, 1) };
    let t = train(arch, &data, &TrainConfig { patience: Some(2), lr: 0.05, ..config(60) });
    let best = t.history.iter().map(|e| e.val).fold(f64::INFINITY, f64::min);
    assert_eq!(t.history[t.best_epoch].val, best);
    assert!(
        t.history.len() <= t.best_epoch + 3,
        "stopped {} epochs after the best",
        t.history.len() - t.best_epoch - 1
    );
}

#[test]
fn a_diverged_run_is_named_and_a_converged_one_passes() {
    let data = bimodal(300, 9);
    let arch =
        |sigma_max| Arch { input: 1, hidden: [8, 8], head: Head::Mixture { k: 2, d: 1, sigma_max, epsilon: None } };
    let good = train(arch(5.0), &data, &config(5));
    assert_eq!(check_converged(&good), Ok(()));
    assert!(good.untrained_val.is_finite() && good.history[good.best_epoch].val < good.untrained_val);
    // A learning rate of 1e10 explodes the loss; a σ_max of 1e-45 makes it infinite.
    let exploded = train(arch(5.0), &data, &TrainConfig { lr: 1e10, ..config(3) });
    let e = check_converged(&exploded).unwrap_err();
    match e {
        Diverged::Exploded { val, untrained, .. } => assert!(val > DIVERGED_FACTOR * untrained.abs().max(1.0)),
        Diverged::NonFinite { val, .. } => assert!(val.is_nan() || val.abs() > 3.4e38),
    }
    assert!(e.to_string().starts_with("training diverged: "), "{e}");
    let tiny = train(arch(1e-45), &data, &config(3));
    let e = check_converged(&tiny).unwrap_err();
    assert!(matches!(e, Diverged::NonFinite { .. }), "{e:?}");
    assert!(e.to_string().contains("not finite in f32"), "{e}");
    // An output of 1e30 in the data: the loss is beyond f32.
    let mut huge = bimodal(300, 9);
    huge.y[(0, 0)] = 1e30;
    let t = train(arch(5.0), &huge, &config(3));
    assert!(check_converged(&t).is_err(), "{:?} {}", t.history, t.untrained_val);
}

#[test]
fn two_threads_are_deterministic_and_train_as_well() {
    let data = bimodal(600, 12);
    let arch = Arch { input: 1, hidden: [16, 16], head: mixture(3, 1) };
    let two = TrainConfig { threads: 2, ..config(8) };
    let a = train(arch, &data, &two);
    let b = train(arch, &data, &two);
    assert_eq!(a.params, b.params, "thread timing must not change the result");
    let one = train(arch, &data, &config(8));
    let (la, l1) = (a.history.last().unwrap().val, one.history.last().unwrap().val);
    assert!((la - l1).abs() < 0.25, "2 threads val loss {la}, 1 thread {l1}");
}

#[test]
fn the_validation_split_keeps_groups_whole() {
    // 40 groups of 10 to 19 rows: whole groups held out, about 10 % of the rows.
    let mut data = bimodal(0, 1);
    let groups: Vec<u64> = (0..40u64).flat_map(|g| std::iter::repeat_n(g, 10 + (g as usize % 10))).collect();
    let n = groups.len();
    data.x = DMatrix::from_fn(n, 1, |r, _| r as f32);
    data.y = DMatrix::from_fn(n, 1, |r, _| r as f32);
    data.groups = groups.clone();
    let cfg = config(1);
    let (val, train) = validation_split(&data, &cfg);
    assert_eq!(val.len() + train.len(), n);
    let held: std::collections::HashSet<u64> = val.iter().map(|&r| groups[r]).collect();
    assert!(train.iter().all(|&r| !held.contains(&groups[r])), "a group on both sides");
    let wanted = (n as f64 * cfg.val_fraction).round() as usize;
    assert!(val.len() >= wanted && val.len() < wanted + 19, "{} validation rows for {wanted} wanted", val.len());
    assert_eq!(validation_split(&data, &cfg), (val.clone(), train.clone()), "seeded");
    // One group only: it stays in training.
    data.groups = vec![7; n];
    assert_eq!(validation_split(&data, &cfg).0.len(), 0);
    // Without groups the split is by rows, as before.
    data.groups.clear();
    assert_eq!(validation_split(&data, &cfg).0.len(), wanted);
}

#[test]
fn spectral_normalisation_bounds_the_hidden_layers_and_draws_from_its_own_stream() {
    let data = bimodal(1000, 4);
    let arch = Arch { input: 1, hidden: [32, 32], head: mixture(3, 1) };
    let plain = train(arch, &data, &config(20));
    // A bound no layer reaches scales nothing, and its power iteration draws
    // from its own stream: the run is the plain one.
    let loose = train(arch, &data, &TrainConfig { spectral_norm: Some(1e9), ..config(20) });
    assert_eq!(plain.params.blocks, loose.params.blocks);
    let norm = |m: &DMatrix<f32>| m.clone().singular_values().max();
    let bound = 0.5;
    assert!(norm(&plain.params.blocks[2]) > bound, "the test needs a layer the bound changes");
    let sn = train(arch, &data, &TrainConfig { spectral_norm: Some(bound as f64), ..config(20) });
    for b in [0, 2] {
        let s = norm(&sn.params.blocks[b]);
        assert!(s <= bound * (1.0 + 1e-4), "block {b}: spectral norm {s} above {bound}");
    }
    assert!(sn.history.iter().all(|e| e.val.is_finite()));
}
