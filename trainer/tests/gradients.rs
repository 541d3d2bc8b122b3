//! Analytic gradients against central finite differences, in f64, for every
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas
//! parameter block of every model.

use mdn_train::model::{forward_backward, Arch, Head, Params, Workspace};
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn check(head: Head, weight_decay: f64, keep: Option<f64>) {
    let arch = Arch { input: 3, hidden: [5, 4], head };
    let mut rng = StdRng::seed_from_u64(11);
    let mut p = Params::<f64>::init(&arch, &mut rng);
    // Non-zero biases so their gradients are exercised too.
    for b in p.blocks.iter_mut().skip(1).step_by(2) {
        b.iter_mut().for_each(|v| *v = rng.random_range(-0.5..0.5));
    }
    let rows = 6;
    let mut ws = Workspace::<f64>::new(&arch, rows);
    ws.x = DMatrix::from_fn(rows, 3, |_, _| rng.random_range(-2.0..2.0));
    ws.y = DMatrix::from_fn(rows, head.outputs(), |_, _| rng.random_range(-1.5..1.5));
    ws.set_dropout(keep, &mut rng); // masks stay fixed for the numeric passes
    forward_backward(&p, &head, weight_decay, &mut ws);
    let analytic = ws.grad.clone();
    let h = 1e-6;
    for (b, name) in Params::<f64>::NAMES.iter().enumerate() {
        for i in 0..p.blocks[b].len() {
            let orig = p.blocks[b][i];
            p.blocks[b][i] = orig + h;
            let up = forward_backward(&p, &head, weight_decay, &mut ws);
            p.blocks[b][i] = orig - h;
            let down = forward_backward(&p, &head, weight_decay, &mut ws);
            p.blocks[b][i] = orig;
            let numeric = (up - down) / (2.0 * h);
            let a = analytic.blocks[b][i];
            let err = (a - numeric).abs() / (a.abs() + numeric.abs()).max(1e-3);
            assert!(err < 1e-5, "{head:?} {name}[{i}]: analytic {a:e}, numeric {numeric:e}, relative error {err:e}");
        }
    }
}

#[test]
fn mdn_gradients() {
    check(Head::Mixture { k: 3, d: 2, sigma_max: 5.0, epsilon: None }, 0.0, None);
}

#[test]
fn mdn_epsilon_form_gradients() {
    check(Head::Mixture { k: 3, d: 2, sigma_max: 5.0, epsilon: Some(1e-6) }, 0.0, None);
    // A large ε makes the difference visible.
    check(Head::Mixture { k: 2, d: 1, sigma_max: 5.0, epsilon: Some(0.5) }, 0.0, None);
}

#[test]
fn density_network_gradients() {
    check(Head::Mixture { k: 1, d: 2, sigma_max: 5.0, epsilon: None }, 0.0, None);
}

#[test]
fn regnet_gradients() {
    check(Head::Linear { d: 2 }, 0.0, None);
}

#[test]
fn weight_decay_gradients() {
    check(Head::Mixture { k: 2, d: 1, sigma_max: 5.0, epsilon: None }, 1e-2, None);
    check(Head::Linear { d: 1 }, 1e-2, None);
}

#[test]
fn dropout_gradients() {
    check(Head::Mixture { k: 1, d: 2, sigma_max: 5.0, epsilon: None }, 1e-6, Some(0.8));
}
