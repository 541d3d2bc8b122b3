//! Fits `mdn-core`'s novelty signals ([`mdn_core::novelty`]) to training
//! data: a k-center coreset of the z-scored inputs and a low-rank Gaussian
//! mixture of the last hidden layer's features.
//!
//! Both fits are deterministic: the coreset starts from the row nearest the
//! centroid and adds the farthest row each step (Gonzalez 1985, the
//! 2-approximation of the k-center problem: no training row is farther from
//! the coreset than twice the best possible covering radius); the mixture's
//! k-means++ start draws from `seed`.

use anyhow::{anyhow, Result};
use mdn_core::novelty::{Coreset, CoresetParts, FeatureDensity, FeatureDensityParts};
use mdn_core::{Network, Scratch};
use nalgebra::{DMatrix, SymmetricEigen};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Coreset rows of the studies (the distribution-shift study, the synthetic
/// one): 2 048 rows of 7 features are 57 KiB of f32.
pub const CORESET_ROWS: usize = 2048;
/// Principal directions of the studies' feature densities.
pub const DENSITY_RANK: usize = 16;
/// Components of the studies' feature densities.
pub const DENSITY_COMPONENTS: usize = 8;
/// Members of the studies' deep ensembles (the MDN and 4 more seeds).
pub const ENSEMBLE_M: usize = 5;
/// The spectral-norm bound of the studies' DDU variant (the feature density
/// of an MDN trained with spectral normalisation): DDU's default
/// coefficient, 3, fixed before the first run. A bound below 1 would make
/// every layer a contraction and pull distinct inputs together in feature
/// space; 3 keeps the network's capacity and bounds its sensitivity.
pub const SPECTRAL_NORM_BOUND: f64 = 3.0;

/// Expectation-maximisation rounds of the feature mixture (at most).
pub const EM_ROUNDS: usize = 200;
/// EM stops when the mean log-likelihood per row improves by less.
pub const EM_TOLERANCE: f64 = 1e-7;
/// A component's variance along a direction is at least this share of the
/// direction's total variance (its eigenvalue): no component collapses onto
/// a few identical rows.
pub const VARIANCE_FLOOR: f64 = 1e-3;

fn squared<const D: usize>(a: &[f32; D], b: &[f32; D]) -> f32 {
    let mut d = 0.0f32;
    for (x, y) in a.iter().zip(b) {
        let e = x - y;
        d += e * e;
    }
    d
}

/// The indices of `n` rows of `points` chosen farthest-first (all of them,
/// in that order, if there are at most `n`).
pub fn k_center<const D: usize>(points: &[[f32; D]], n: usize) -> Vec<usize> {
    if points.is_empty() || n == 0 {
        return Vec::new();
    }
    let mut centroid = [0.0f64; D];
    for p in points {
        for (c, &v) in centroid.iter_mut().zip(p) {
            *c += f64::from(v);
        }
    }
    let centroid: [f32; D] = centroid.map(|c| (c / points.len() as f64) as f32);
    let mut nearest: Vec<f32> = points.iter().map(|p| squared(p, &centroid)).collect();
    let first = argmax(nearest.iter().map(|d| -d));
    let mut chosen = vec![first];
    nearest = points.iter().map(|p| squared(p, &points[first])).collect();
    while chosen.len() < n.min(points.len()) {
        let next = argmax(nearest.iter().copied());
        if nearest[next] <= 0.0 {
            break; // the rest duplicate chosen rows
        }
        chosen.push(next);
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(squared(p, &points[next]));
        }
    }
    chosen
}

/// The first position of the largest value.
fn argmax(v: impl Iterator<Item = f32>) -> usize {
    let mut best = (0, f32::NEG_INFINITY);
    for (i, x) in v.enumerate() {
        if x > best.1 {
            best = (i, x);
        }
    }
    best.0
}

/// The coreset of at most `N` rows of the raw feature rows `rows`,
/// z-scored with the network's input statistics `mean` and `std`.
///
/// # Errors
/// No finite row, or statistics the coreset refuses.
pub fn coreset<const IN: usize, const N: usize>(
    mean: &[f32; IN],
    std: &[f32; IN],
    rows: &[[f32; IN]],
) -> Result<Box<Coreset<IN, N>>> {
    let z: Vec<[f32; IN]> = rows
        .iter()
        .filter(|r| r.iter().all(|v| v.is_finite()))
        .map(|r| std::array::from_fn(|i| mdn_core::z_score(r[i], mean[i], std[i])))
        .collect();
    let chosen = k_center(&z, N);
    if chosen.is_empty() {
        return Err(anyhow!("no finite feature row for the coreset"));
    }
    let mut parts = Box::new(CoresetParts { input_mean: *mean, input_std: *std, rows_z: [[0.0; IN]; N], rows: 0 });
    for (slot, &i) in parts.rows_z.iter_mut().zip(&chosen) {
        *slot = z[i];
    }
    parts.rows = chosen.len();
    Ok(Box::new(Coreset::from_parts(*parts).map_err(|e| anyhow!("coreset: {e}"))?))
}

/// The last hidden layer's features of `net` on each raw row (rows the
/// network refuses are left out).
pub fn features<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize>(
    net: &Network<IN, H1, H2, K, D>,
    rows: &[[f32; IN]],
) -> Vec<[f32; H2]> {
    let mut scratch = Scratch::<H1, H2>::new();
    rows.iter().filter_map(|x| net.evaluate(x, &mut scratch).ok().map(|_| *scratch.features())).collect()
}

/// The feature density's score of `h` computed exactly (f64, no
/// cancellation beyond f64's): the reference both arithmetics are checked
/// against, since the f32 score itself loses digits when `‖u‖²` and `Σ y²`
/// nearly cancel, as they do on a trained network's nearly degenerate last
/// layer.
pub fn exact_density_score<const H: usize, const R: usize, const C: usize>(
    p: &mdn_core::novelty::FeatureDensityParts<H, R, C>,
    h: &[f32; H],
) -> f64 {
    let u: Vec<f64> = h.iter().zip(&p.mean).map(|(&h, &m)| f64::from(h) - f64::from(m)).collect();
    let y: Vec<f64> = p.basis.iter().map(|w| w.iter().zip(&u).map(|(&w, u)| f64::from(w) * u).sum()).collect();
    let norm: f64 = u.iter().map(|u| u * u).sum();
    let residual = (norm - y.iter().map(|y| y * y).sum::<f64>()).max(0.0);
    let best = p
        .centres
        .iter()
        .zip(&p.precisions)
        .zip(&p.offsets)
        .map(|((m, q), &o)| {
            y.iter().zip(m).zip(q).map(|((y, &m), &q)| f64::from(q) * (y - f64::from(m)).powi(2)).sum::<f64>()
                + f64::from(o)
        })
        .fold(f64::INFINITY, f64::min);
    best + f64::from(p.residual_precision) * residual
}

/// Fits the feature density: the top `R` principal directions of
/// `features`, the residual's variance, and a `C`-component diagonal
/// Gaussian mixture of the projections by EM (k-means++ start from `seed`).
///
/// # Errors
/// Fewer rows than `C` or than 2, or a fit the density refuses.
pub fn feature_density<const H: usize, const R: usize, const C: usize>(
    features: &[[f32; H]],
    seed: u64,
) -> Result<Box<FeatureDensity<H, R, C>>> {
    let n = features.len();
    if n < C.max(2) || R > H || R == 0 || C == 0 {
        return Err(anyhow!("feature density: {n} rows for {C} components, rank {R} of {H}"));
    }
    let x = DMatrix::<f64>::from_fn(n, H, |i, j| f64::from(features[i][j]));
    let mean: Vec<f64> = (0..H).map(|j| x.column(j).sum() / n as f64).collect();
    let centred = DMatrix::<f64>::from_fn(n, H, |i, j| x[(i, j)] - mean[j]);
    let cov = centred.transpose() * &centred / n as f64;
    let eig = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..H).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let top: Vec<usize> = order[..R].to_vec();
    let total: f64 = eig.eigenvalues.iter().map(|v| v.max(0.0)).sum();
    let kept: f64 = top.iter().map(|&k| eig.eigenvalues[k].max(0.0)).sum();
    let residual_var = if H > R { ((total - kept) / (H - R) as f64).max(1e-12) } else { f64::INFINITY };
    let basis: [[f32; H]; R] = std::array::from_fn(|r| std::array::from_fn(|j| eig.eigenvectors[(j, top[r])] as f32));
    // Project with the f32 basis, as the evaluator will.
    let y: Vec<[f64; R]> = (0..n)
        .map(|i| std::array::from_fn(|r| (0..H).map(|j| f64::from(basis[r][j]) * centred[(i, j)]).sum()))
        .collect();
    let floors: [f64; R] = std::array::from_fn(|r| VARIANCE_FLOOR * eig.eigenvalues[top[r]].max(1e-12));
    let gmm = em::<R, C>(&y, &floors, seed);
    let parts = FeatureDensityParts {
        mean: std::array::from_fn(|j| mean[j] as f32),
        basis,
        centres: gmm.means.map(|m| m.map(|v| v as f32)),
        precisions: gmm.vars.map(|v| v.map(|v| (1.0 / v) as f32)),
        offsets: offsets(&gmm),
        residual_precision: if residual_var.is_finite() { (1.0 / residual_var) as f32 } else { 0.0 },
    };
    Ok(Box::new(FeatureDensity::from_parts(parts).map_err(|e| anyhow!("feature density: {e}"))?))
}

/// Each component's `Σ_r ln var − 2 ln weight`, less the smallest (so all
/// are ≥ 0, as the evaluator requires).
fn offsets<const R: usize, const C: usize>(g: &Gmm<R, C>) -> [f32; C] {
    let o: [f64; C] = std::array::from_fn(|c| g.vars[c].iter().map(|v| v.ln()).sum::<f64>() - 2.0 * g.weights[c].ln());
    let min = o.iter().copied().fold(f64::INFINITY, f64::min);
    o.map(|v| (v - min) as f32)
}

/// A diagonal Gaussian mixture.
struct Gmm<const R: usize, const C: usize> {
    weights: [f64; C],
    means: [[f64; R]; C],
    vars: [[f64; R]; C],
}

/// `ln` of component `c`'s weighted density at `y`, up to `−R/2 ln 2π`.
fn log_term<const R: usize, const C: usize>(g: &Gmm<R, C>, c: usize, y: &[f64; R]) -> f64 {
    let mut s = g.weights[c].ln();
    for ((&y, &m), &v) in y.iter().zip(&g.means[c]).zip(&g.vars[c]) {
        let e = y - m;
        s -= 0.5 * (v.ln() + e * e / v);
    }
    s
}

/// EM from a k-means++ start (seeded); variances floored per direction.
fn em<const R: usize, const C: usize>(y: &[[f64; R]], floors: &[f64; R], seed: u64) -> Gmm<R, C> {
    let n = y.len();
    let mut rng = StdRng::seed_from_u64(seed);
    let dist = |a: &[f64; R], b: &[f64; R]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let mut centres = vec![y[rng.random_range(0..n)]];
    while centres.len() < C {
        let d: Vec<f64> = y.iter().map(|p| centres.iter().map(|c| dist(p, c)).fold(f64::INFINITY, f64::min)).collect();
        let sum: f64 = d.iter().sum();
        let pick = if sum > 0.0 {
            let mut t = rng.random::<f64>() * sum;
            d.iter()
                .position(|&v| {
                    t -= v;
                    t <= 0.0
                })
                .unwrap_or(n - 1)
        } else {
            rng.random_range(0..n)
        };
        centres.push(y[pick]);
    }
    let mut global = [0.0; R];
    for r in 0..R {
        let m = y.iter().map(|p| p[r]).sum::<f64>() / n as f64;
        global[r] = (y.iter().map(|p| (p[r] - m).powi(2)).sum::<f64>() / n as f64).max(floors[r]);
    }
    let mut g =
        Gmm::<R, C> { weights: [1.0 / C as f64; C], means: std::array::from_fn(|c| centres[c]), vars: [global; C] };
    let mut last = f64::NEG_INFINITY;
    let mut resp = vec![[0.0f64; C]; n];
    for _ in 0..EM_ROUNDS {
        let mut ll = 0.0;
        for (p, w) in y.iter().zip(resp.iter_mut()) {
            let t: [f64; C] = std::array::from_fn(|c| log_term(&g, c, p));
            let m = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let s: f64 = t.iter().map(|v| (v - m).exp()).sum();
            ll += m + s.ln();
            *w = t.map(|v| (v - m).exp() / s);
        }
        ll /= n as f64;
        for c in 0..C {
            let nc: f64 = resp.iter().map(|w| w[c]).sum();
            if nc < 1e-9 {
                // An empty component keeps its place at the global spread.
                g.weights[c] = 1e-12;
                g.vars[c] = global;
                continue;
            }
            g.weights[c] = nc / n as f64;
            for r in 0..R {
                let m = y.iter().zip(&resp).map(|(p, w)| w[c] * p[r]).sum::<f64>() / nc;
                let v = y.iter().zip(&resp).map(|(p, w)| w[c] * (p[r] - m).powi(2)).sum::<f64>() / nc;
                g.means[c][r] = m;
                g.vars[c][r] = v.max(floors[r]);
            }
        }
        if (ll - last).abs() < EM_TOLERANCE {
            break;
        }
        last = ll;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdn_core::__test_rng::SplitMix64;

    #[test]
    fn k_center_is_farthest_first_and_stops_at_duplicates() {
        let mut rng = SplitMix64(11);
        let pts: Vec<[f32; 2]> = (0..400).map(|_| [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)]).collect();
        let chosen = k_center(&pts, 16);
        assert_eq!(chosen.len(), 16);
        let radius = |set: &[usize]| {
            pts.iter()
                .map(|p| set.iter().map(|&i| squared(p, &pts[i])).fold(f32::INFINITY, f32::min))
                .fold(0.0, f32::max)
        };
        // Farthest-first: each added row is the farthest from the ones before.
        for k in 1..chosen.len() {
            let d = chosen[..k].iter().map(|&i| squared(&pts[chosen[k]], &pts[i])).fold(f32::INFINITY, f32::min);
            assert!((d - radius(&chosen[..k])).abs() < 1e-6);
        }
        // Duplicates stop the selection; fewer rows than asked give them all.
        assert_eq!(k_center(&[[1.0f32, 2.0]; 5], 3).len(), 1);
        assert_eq!(k_center(&pts[..3], 10).len(), 3);
    }

    #[test]
    fn the_coreset_holds_z_scored_training_rows() {
        let rows = [[1.0f32, 10.0], [3.0, 10.0], [2.0, 20.0]];
        let c = coreset::<2, 8>(&[2.0, 10.0], &[1.0, 10.0], &rows).unwrap();
        assert_eq!(c.rows(), 3);
        for r in &rows {
            assert_eq!(c.distance_sq(r).unwrap(), 0.0);
        }
        assert_eq!(c.distance_sq(&[2.0, 10.0]).unwrap(), 1.0);
        assert!(coreset::<2, 8>(&[0.0; 2], &[1.0; 2], &[[f32::NAN, 0.0]]).is_err());
    }

    #[test]
    fn the_density_scores_off_data_features_higher() {
        // Features near a 2-plane of 6 dimensions, in two clusters.
        let mut rng = SplitMix64(5);
        let feats: Vec<[f32; 6]> = (0..2000)
            .map(|i| {
                let (a, b) = if i % 2 == 0 { (0.5, 0.0) } else { (-0.5, 0.3) };
                let (s, t) = (a + 0.05 * rng.uniform(-1.0, 1.0), b + 0.05 * rng.uniform(-1.0, 1.0));
                let noise = |r: &mut SplitMix64| 0.001 * r.uniform(-1.0, 1.0);
                [s, t, s - t, noise(&mut rng), noise(&mut rng), noise(&mut rng)]
            })
            .collect();
        let d = feature_density::<6, 2, 2>(&feats, 1).unwrap();
        let typical: Vec<f32> = feats[..100].iter().map(|h| d.score(h).unwrap()).collect();
        let worst = typical.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        // Between the clusters, in the plane: rarer than every typical row.
        assert!(d.score(&[0.0, 0.15, -0.15, 0.0, 0.0, 0.0]).unwrap() > worst);
        // At a cluster but off the plane: rarer too.
        assert!(d.score(&[0.5, 0.0, 0.5, 0.1, 0.0, 0.0]).unwrap() > worst);
        // Deterministic from its seed.
        assert_eq!(feature_density::<6, 2, 2>(&feats, 1).unwrap().to_parts(), d.to_parts());
        assert!(feature_density::<6, 2, 4>(&feats[..3], 1).is_err());
    }
}
