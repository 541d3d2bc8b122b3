//! A diagonal Gaussian mixture and its sampling-free variance decomposition
//! (documented on [`Mixture`]).

use crate::Error;

/// π, μ and Σ of a `K`-component mixture over `R^D`, and its sampling-free
/// variance decomposition.
///
/// For weights `π_k`, means `μ_k ∈ R^D` and diagonal variances `Σ_k ∈ R^D`
/// (paper eqs. 6–11):
///
/// | quantity | formula | meaning |
/// |---|---|---|
/// | mean | `m = Σ_k π_k μ_k` | `E[y \| x]` |
/// | explained variance | `Σ_k π_k (μ_k − m)²` | epistemic, `V_k(E[y \| x, k])` |
/// | unexplained variance | `Σ_k π_k Σ_k` | aleatoric, `E_k[V(y \| x, k)]` |
/// | total variance | explained + unexplained | `V(y \| x)` |
///
/// Each is available per output dimension (`[f32; D]`) and summed over the
/// dimensions (the paper's scalar, [`Uncertainty::explained_sum`]). All are in
/// the units of `y` squared.
///
/// Invariants when produced by [`crate::Network::evaluate`]: every number is
/// finite, `π_k ≥ 0`, `Σ π_k = 1` (to rounding) and every `Σ_kd > 0`.
///
/// ```
/// use mdn_core::Mixture;
///
/// // Two equally likely components at y = −1 and y = +1, each of variance 0.5.
/// let m = Mixture::<2, 1> { weights: [0.5, 0.5], means: [[-1.0], [1.0]], variances: [[0.5], [0.5]] };
/// let u = m.uncertainty();
/// assert_eq!(u.mean, [0.0]);
/// assert_eq!(u.explained, [1.0]);   // ½·(−1)² + ½·1²: the components disagree
/// assert_eq!(u.unexplained, [0.5]); // ½·0.5 + ½·0.5: the noise in each
/// assert_eq!(u.total_sum(), 1.5);
/// assert_eq!(m.map_component(), 0); // ties go to the lowest index
/// assert!(m.log_density(&[f32::NAN]).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixture<const K: usize, const D: usize> {
    /// Mixture weights π_k (a point of the K-simplex).
    pub weights: [f32; K],
    /// Component means μ_k, in output units.
    pub means: [[f32; D]; K],
    /// Diagonal component variances Σ_k, in output units squared (> 0).
    pub variances: [[f32; D]; K],
}

/// The variance decomposition of one prediction, computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty<const D: usize> {
    /// Mixture mean `E[y|x]` per output dimension.
    pub mean: [f32; D],
    /// Explained (epistemic) variance per output dimension.
    pub explained: [f32; D],
    /// Unexplained (aleatoric) variance per output dimension.
    pub unexplained: [f32; D],
}

impl<const D: usize> Uncertainty<D> {
    /// Total variance per dimension: explained + unexplained.
    pub fn total(&self) -> [f32; D] {
        let mut t = self.explained;
        for (t, u) in t.iter_mut().zip(&self.unexplained) {
            *t += u;
        }
        t
    }

    /// Explained variance summed over dimensions (the paper's scalar).
    pub fn explained_sum(&self) -> f32 {
        sum(&self.explained)
    }

    /// Unexplained variance summed over dimensions.
    pub fn unexplained_sum(&self) -> f32 {
        sum(&self.unexplained)
    }

    /// Total variance summed over dimensions: `explained_sum + unexplained_sum`.
    pub fn total_sum(&self) -> f32 {
        self.explained_sum() + self.unexplained_sum()
    }

    /// `true` when every field is finite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.mean) && all_finite(&self.explained) && all_finite(&self.unexplained)
    }
}

/// Per-component split of the total variance (paper eq. 11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComponentSplit<const D: usize> {
    /// `Σ_k`: the component's own (aleatoric) variance per dimension.
    pub aleatoric: [f32; D],
    /// `(μ_k − m)²`: the component's distance from the mixture mean (epistemic).
    pub epistemic: [f32; D],
}

impl<const K: usize, const D: usize> Mixture<K, D> {
    /// Mixture mean `Σ_k π_k μ_k` per dimension.
    pub fn mean(&self) -> [f32; D] {
        let mut m = [0.0f32; D];
        mean_into(&self.weights, self.means.as_flattened(), &mut m);
        m
    }

    /// The whole decomposition (mean, explained, unexplained) in one pass over
    /// the components after the mean.
    pub fn uncertainty(&self) -> Uncertainty<D> {
        let mut u = Uncertainty { mean: [0.0; D], explained: [0.0; D], unexplained: [0.0; D] };
        uncertainty_into(
            &self.weights,
            self.means.as_flattened(),
            self.variances.as_flattened(),
            &mut u.mean,
            &mut u.explained,
            &mut u.unexplained,
        );
        u
    }

    /// Explained variance per dimension, `Σ_k π_k (μ_kd − m_d)²`.
    pub fn explained(&self) -> [f32; D] {
        self.uncertainty().explained
    }

    /// Unexplained variance per dimension, `Σ_k π_k Σ_kd`.
    pub fn unexplained(&self) -> [f32; D] {
        self.uncertainty().unexplained
    }

    /// Total variance per dimension.
    pub fn total(&self) -> [f32; D] {
        self.uncertainty().total()
    }

    /// Paper eq. 11 for component `k`; `None` if `k ≥ K`.
    pub fn component_split(&self, k: usize) -> Option<ComponentSplit<D>> {
        let mean = self.mean();
        let mu = self.means.get(k)?;
        let var = self.variances.get(k)?;
        let mut epistemic = [0.0f32; D];
        for ((e, &u), &m) in epistemic.iter_mut().zip(mu).zip(&mean) {
            let d = u - m;
            *e = d * d;
        }
        Some(ComponentSplit { aleatoric: *var, epistemic })
    }

    /// Index of the largest weight (the MAP component); the lowest index wins
    /// ties (and a degenerate `K = 0` mixture gives 0).
    pub fn map_component(&self) -> usize {
        map_component(&self.weights)
    }

    /// Mean of the MAP component (paper Sec. III-B).
    pub fn map_prediction(&self) -> [f32; D] {
        self.means.get(self.map_component()).copied().unwrap_or([0.0; D])
    }

    /// `ln p(y) = ln Σ_k π_k N(y; μ_k, diag Σ_k)`, by log-sum-exp.
    ///
    /// Components with `π_k = 0` contribute nothing. Returns `−∞` when `y` is
    /// so far from every component that all terms underflow.
    ///
    /// # Errors
    /// [`Error::NonFiniteInput`] if an element of `y` is NaN or ±∞.
    pub fn log_density(&self, y: &[f32; D]) -> Result<f32, Error> {
        log_density(&self.weights, self.means.as_flattened(), self.variances.as_flattened(), y)
    }

    /// `true` when every weight, mean and variance is finite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.weights)
            && self.means.iter().all(|m| all_finite(m))
            && self.variances.iter().all(|v| all_finite(v))
    }
}

// The math over flat slices, shared by `Mixture` and `DynNetwork` so both
// give the same bits. `means` and `variances` hold `K·D` values, component
// by component (`k·D + d`); `D` is the length of the output slice(s).

/// `mean[d] = Σ_k π_k μ_kd`.
pub(crate) fn mean_into(weights: &[f32], means: &[f32], mean: &mut [f32]) {
    let d = mean.len();
    mean.iter_mut().for_each(|m| *m = 0.0);
    for (&p, mu) in weights.iter().zip(means.chunks_exact(d.max(1))) {
        for (m, &u) in mean.iter_mut().zip(mu) {
            *m += p * u;
        }
    }
}

/// Mean, explained and unexplained variance per dimension (all `D` long).
pub(crate) fn uncertainty_into(
    weights: &[f32],
    means: &[f32],
    variances: &[f32],
    mean: &mut [f32],
    explained: &mut [f32],
    unexplained: &mut [f32],
) {
    mean_into(weights, means, mean);
    let d = mean.len().max(1);
    explained.iter_mut().chain(unexplained.iter_mut()).for_each(|v| *v = 0.0);
    for ((&p, mu), var) in weights.iter().zip(means.chunks_exact(d)).zip(variances.chunks_exact(d)) {
        for (((e, u), (&mu, &v)), &m) in
            explained.iter_mut().zip(unexplained.iter_mut()).zip(mu.iter().zip(var)).zip(mean.iter())
        {
            let dev = mu - m;
            *e += p * (dev * dev);
            *u += p * v;
        }
    }
}

/// Index of the largest weight; the lowest index wins ties; 0 if empty.
pub(crate) fn map_component(weights: &[f32]) -> usize {
    let mut best = 0;
    let mut best_w = f32::NEG_INFINITY;
    for (k, &w) in weights.iter().enumerate() {
        if w > best_w {
            best = k;
            best_w = w;
        }
    }
    best
}

/// `ln Σ_k π_k N(y; μ_k, diag Σ_k)` with `D = y.len()`.
pub(crate) fn log_density(weights: &[f32], means: &[f32], variances: &[f32], y: &[f32]) -> Result<f32, Error> {
    check_finite(y)?;
    const LN_2PI: f32 = 1.837_877_1;
    let d = y.len().max(1);
    // Running log-sum-exp: no buffer of K terms needed.
    let mut max = f32::NEG_INFINITY;
    let mut sum = 0.0f32;
    for ((&p, mu), var) in weights.iter().zip(means.chunks_exact(d)).zip(variances.chunks_exact(d)) {
        if p <= 0.0 {
            continue;
        }
        let mut q = 0.0f32;
        for ((&y, &m), &v) in y.iter().zip(mu).zip(var) {
            let r = y - m;
            q += LN_2PI + libm::logf(v) + r * r / v;
        }
        let t = libm::logf(p) - 0.5 * q;
        if t > max {
            sum = sum * libm::expf(max - t) + 1.0;
            max = t;
        } else {
            sum += libm::expf(t - max);
        }
    }
    if max == f32::NEG_INFINITY || max.is_nan() {
        return Ok(max);
    }
    Ok(max + libm::logf(sum))
}

fn sum(v: &[f32]) -> f32 {
    v.iter().fold(0.0, |a, &b| a + b)
}

pub(crate) fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// `Err(NonFiniteInput { index })` for the first NaN or ±∞ element.
pub(crate) fn check_finite(v: &[f32]) -> Result<(), Error> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFiniteInput { index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_component() -> Mixture<2, 2> {
        Mixture { weights: [0.25, 0.75], means: [[1.0, -2.0], [3.0, 2.0]], variances: [[0.5, 1.0], [2.0, 0.25]] }
    }

    #[test]
    fn hand_computed_two_components() {
        let m = two_component();
        // mean = 0.25·(1, −2) + 0.75·(3, 2) = (2.5, 1)
        assert_eq!(m.mean(), [2.5, 1.0]);
        let u = m.uncertainty();
        // explained_d = Σ π (μ − m)²: d0: .25·2.25 + .75·.25 = .75; d1: .25·9 + .75·1 = 3
        assert_eq!(u.explained, [0.75, 3.0]);
        // unexplained_d = Σ π Σ: d0: .125 + 1.5 = 1.625; d1: .25 + .1875 = .4375
        assert_eq!(u.unexplained, [1.625, 0.4375]);
        assert_eq!(u.total(), [2.375, 3.4375]);
        assert_eq!(u.explained_sum(), 3.75);
        assert_eq!(u.unexplained_sum(), 2.0625);
        assert_eq!(u.total_sum(), 5.8125);
        assert_eq!((m.explained(), m.unexplained(), m.total()), (u.explained, u.unexplained, u.total()));
        assert!(m.is_finite() && u.is_finite());
        assert_eq!(m.map_component(), 1);
        assert_eq!(m.map_prediction(), [3.0, 2.0]);
        let s = m.component_split(0).unwrap();
        assert_eq!(s.aleatoric, [0.5, 1.0]);
        assert_eq!(s.epistemic, [2.25, 9.0]);
        assert!(m.component_split(2).is_none());
    }

    /// One non-finite value in any field makes the whole non-finite.
    #[test]
    fn one_non_finite_value_anywhere_is_not_finite() {
        let u = two_component().uncertainty();
        for field in 0..3 {
            for bad in [f32::NAN, f32::INFINITY] {
                let mut v = u;
                [&mut v.mean, &mut v.explained, &mut v.unexplained][field][1] = bad;
                assert!(!v.is_finite(), "uncertainty field {field}: {bad}");
                let mut m = two_component();
                match field {
                    0 => m.weights[1] = bad,
                    1 => m.means[1][0] = bad,
                    _ => m.variances[0][1] = bad,
                }
                assert!(!m.is_finite(), "mixture field {field}: {bad}");
            }
        }
    }

    #[test]
    fn single_component_has_zero_explained_variance() {
        let m = Mixture::<1, 3> { weights: [1.0], means: [[0.3, -7.0, 1e6]], variances: [[0.1, 0.2, 0.3]] };
        let u = m.uncertainty();
        assert_eq!(u.explained, [0.0; 3]);
        assert_eq!(u.unexplained, [0.1, 0.2, 0.3]);
    }

    #[test]
    fn identical_components_behave_like_one() {
        let m = Mixture::<4, 1> { weights: [0.1, 0.2, 0.3, 0.4], means: [[2.0]; 4], variances: [[0.5]; 4] };
        let u = m.uncertainty();
        assert_eq!(u.mean, [2.0]);
        assert_eq!(u.explained, [0.0]);
        assert!((u.unexplained[0] - 0.5).abs() < 1e-7);
        let one = Mixture::<1, 1> { weights: [1.0], means: [[2.0]], variances: [[0.5]] };
        let y = [2.7];
        assert!((m.log_density(&y).unwrap() - one.log_density(&y).unwrap()).abs() < 1e-6);
    }

    #[test]
    fn log_density_hand_computed() {
        // N(0; 0, 1) = 1/√(2π) → ln = −0.918 938 5
        let m = Mixture::<1, 1> { weights: [1.0], means: [[0.0]], variances: [[1.0]] };
        assert!((m.log_density(&[0.0]).unwrap() + 0.918_938_5).abs() < 1e-6);
        // Two equal halves at ±1, variance 1, evaluated at 0: both terms equal N(1;0,1).
        let m = Mixture::<2, 1> { weights: [0.5, 0.5], means: [[-1.0], [1.0]], variances: [[1.0], [1.0]] };
        assert!((m.log_density(&[0.0]).unwrap() - (-0.918_938_5 - 0.5)).abs() < 1e-6);
        assert_eq!(m.log_density(&[f32::NAN]), Err(Error::NonFiniteInput { index: 0 }));
        // Far away: every term underflows in linear space but log-sum-exp stays finite.
        let far = m.log_density(&[1e3]).unwrap();
        assert!(far.is_finite() && far < -4.0e5);
        // Farther than f32 can square: every term is −∞, and so is the sum (not NaN).
        assert_eq!(m.log_density(&[1e30]), Ok(f32::NEG_INFINITY));
    }

    #[test]
    fn zero_weight_components_are_ignored() {
        let m = Mixture::<2, 1> { weights: [0.0, 1.0], means: [[100.0], [0.0]], variances: [[1e-30], [1.0]] };
        assert!((m.log_density(&[0.0]).unwrap() + 0.918_938_5).abs() < 1e-6);
        assert_eq!(m.map_component(), 1);
    }
}
