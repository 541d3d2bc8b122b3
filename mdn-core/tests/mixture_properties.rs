//! Property tests of the variance decomposition and log-density.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use mdn_core::Mixture;
use proptest::prelude::*;

const K: usize = 5;
const D: usize = 2;

fn mixture() -> impl Strategy<Value = Mixture<K, D>> {
    (
        prop::array::uniform5(0.01f32..1.0),
        prop::array::uniform5(prop::array::uniform2(-10.0f32..10.0)),
        prop::array::uniform5(prop::array::uniform2(1e-3f32..5.0)),
    )
        .prop_map(|(w, means, variances)| {
            let s: f32 = w.iter().sum();
            Mixture { weights: w.map(|v| v / s), means, variances }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn total_is_explained_plus_unexplained(m in mixture()) {
        let u = m.uncertainty();
        // Against the independent second-moment form V = Σ π (Σ + μ²) − m², in f64.
        for d in 0..D {
            let mean: f64 = (0..K).map(|k| m.weights[k] as f64 * m.means[k][d] as f64).sum();
            let second: f64 = (0..K)
                .map(|k| m.weights[k] as f64 * (m.variances[k][d] as f64 + (m.means[k][d] as f64).powi(2)))
                .sum();
            let total = second - mean * mean;
            let got = u.total()[d] as f64;
            prop_assert!((got - total).abs() <= 1e-5 * total.abs().max(1.0), "d={d}: {got} vs {total}");
            prop_assert_eq!(u.total()[d], u.explained[d] + u.unexplained[d]);
        }
        let sum = u.explained_sum() + u.unexplained_sum();
        prop_assert!((u.total_sum() - sum).abs() <= 1e-5 * sum.abs());
    }

    #[test]
    fn variances_are_non_negative(m in mixture()) {
        let u = m.uncertainty();
        prop_assert!(u.explained.iter().chain(&u.unexplained).all(|&v| v >= 0.0));
        for k in 0..K {
            let s = m.component_split(k).unwrap();
            prop_assert!(s.aleatoric.iter().chain(&s.epistemic).all(|&v| v >= 0.0));
        }
    }

    #[test]
    fn invariant_under_permuting_components(m in mixture(), perm in Just([0usize, 1, 2, 3, 4]).prop_shuffle()) {
        let p = Mixture {
            weights: perm.map(|k| m.weights[k]),
            means: perm.map(|k| m.means[k]),
            variances: perm.map(|k| m.variances[k]),
        };
        let (a, b) = (m.uncertainty(), p.uncertainty());
        for d in 0..D {
            let tol = |x: f32| 1e-5 * x.abs().max(1.0);
            prop_assert!((a.mean[d] - b.mean[d]).abs() <= tol(a.mean[d]));
            prop_assert!((a.explained[d] - b.explained[d]).abs() <= tol(a.explained[d]));
            prop_assert!((a.unexplained[d] - b.unexplained[d]).abs() <= tol(a.unexplained[d]));
        }
        let y = [0.5, -1.5];
        let (la, lb) = (m.log_density(&y).unwrap(), p.log_density(&y).unwrap());
        prop_assert!((la - lb).abs() <= 1e-4 * la.abs().max(1.0));
        prop_assert_eq!(m.map_prediction(), p.map_prediction());
    }

    #[test]
    fn mean_lies_inside_the_components_bounding_box(m in mixture()) {
        let mean = m.mean();
        for d in 0..D {
            let lo = m.means.iter().map(|mu| mu[d]).fold(f32::INFINITY, f32::min);
            let hi = m.means.iter().map(|mu| mu[d]).fold(f32::NEG_INFINITY, f32::max);
            let slack = 1e-5 * lo.abs().max(hi.abs()).max(1.0);
            prop_assert!(mean[d] >= lo - slack && mean[d] <= hi + slack);
        }
    }

    #[test]
    fn log_density_matches_the_direct_formula(m in mixture(), y in prop::array::uniform2(-10.0f32..10.0)) {
        let direct: f64 = (0..K)
            .map(|k| {
                let mut p = m.weights[k] as f64;
                for d in 0..D {
                    let v = m.variances[k][d] as f64;
                    let r = y[d] as f64 - m.means[k][d] as f64;
                    p *= (-0.5 * r * r / v).exp() / (2.0 * std::f64::consts::PI * v).sqrt();
                }
                p
            })
            .sum();
        // Only where the direct form does not underflow.
        prop_assume!(direct > 1e-30);
        let got = m.log_density(&y).unwrap() as f64;
        prop_assert!((got - direct.ln()).abs() <= 1e-4 * direct.ln().abs().max(1.0), "{got} vs {}", direct.ln());
    }
}
