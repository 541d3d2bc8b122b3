//! A diagonal Gaussian mixture and its sampling-free variance decomposition.
//!
//! For a mixture with weights `π_k`, means `μ_k ∈ R^D` and diagonal variances
//! `Σ_k ∈ R^D` (paper eqs. 6–11):
//!
//! | quantity | formula | meaning |
//! |---|---|---|
//! | mean | `m = Σ_k π_k μ_k` | `E[y|x]` |
//! | explained variance | `Σ_k π_k (μ_k − m)²` | epistemic, `V_k(E[y|x,k])` |
//! | unexplained variance | `Σ_k π_k Σ_k` | aleatoric, `E_k[V(y|x,k)]` |
//! | total variance | explained + unexplained | `V(y|x)` |
//!
//! Each is available per output dimension (`[f32; D]`) and summed over the
//! dimensions (the paper's scalar). All are in the units of `y` squared.

use crate::Error;

/// π, μ and Σ of a `K`-component mixture over `R^D`.
///
/// Invariants when produced by [`crate::Network::evaluate`]: every number is
/// finite, `π_k ≥ 0`, `Σ π_k = 1` (to rounding) and every `Σ_kd > 0`.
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
        for (&p, mu) in self.weights.iter().zip(&self.means) {
            for (m, &u) in m.iter_mut().zip(mu) {
                *m += p * u;
            }
        }
        m
    }

    /// The whole decomposition (mean, explained, unexplained) in one pass over
    /// the components after the mean.
    pub fn uncertainty(&self) -> Uncertainty<D> {
        let mean = self.mean();
        let mut explained = [0.0f32; D];
        let mut unexplained = [0.0f32; D];
        for ((&p, mu), var) in self.weights.iter().zip(&self.means).zip(&self.variances) {
            for (((e, u), (&mu, &v)), &m) in
                explained.iter_mut().zip(unexplained.iter_mut()).zip(mu.iter().zip(var)).zip(&mean)
            {
                let d = mu - m;
                *e += p * (d * d);
                *u += p * v;
            }
        }
        Uncertainty { mean, explained, unexplained }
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
    /// ties. Returns 0 when `K = 0` is impossible by construction (K ≥ 1).
    pub fn map_component(&self) -> usize {
        let mut best = 0;
        let mut best_w = f32::NEG_INFINITY;
        for (k, &w) in self.weights.iter().enumerate() {
            if w > best_w {
                best = k;
                best_w = w;
            }
        }
        best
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
        check_finite(y)?;
        const LN_2PI: f32 = 1.837_877_1;
        let mut terms = [f32::NEG_INFINITY; K];
        for (((t, &p), mu), var) in terms.iter_mut().zip(&self.weights).zip(&self.means).zip(&self.variances) {
            if p <= 0.0 {
                continue;
            }
            let mut q = 0.0f32;
            for ((&y, &m), &v) in y.iter().zip(mu).zip(var) {
                let d = y - m;
                q += LN_2PI + libm::logf(v) + d * d / v;
            }
            *t = libm::logf(p) - 0.5 * q;
        }
        Ok(log_sum_exp(&terms))
    }

    /// `true` when every weight, mean and variance is finite.
    pub fn is_finite(&self) -> bool {
        all_finite(&self.weights)
            && self.means.iter().all(|m| all_finite(m))
            && self.variances.iter().all(|v| all_finite(v))
    }
}

/// `ln Σ exp(t_i)` with the maximum subtracted; `−∞` for an empty or all-`−∞` input.
pub fn log_sum_exp(terms: &[f32]) -> f32 {
    let m = terms.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if m == f32::NEG_INFINITY || m.is_nan() {
        return m;
    }
    let s: f32 = terms.iter().map(|&t| libm::expf(t - m)).sum();
    m + libm::logf(s)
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
