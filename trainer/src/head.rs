//! What a network predicts: a Gaussian mixture (MDN, density network) or
//! a linear head (RegNet), and the head layer's width.

/// What the network predicts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Head {
    /// A K-component diagonal Gaussian mixture over D outputs (MDN; K = 1 is
    /// the density network). Head columns: K logits, K·D means (`k·D + d`),
    /// K·D raw variances; Σ = σ_max · sigmoid(raw), normalised units.
    Mixture {
        /// Components.
        k: usize,
        /// Output dimension.
        d: usize,
        /// σ_max of paper eq. 3.
        sigma_max: f64,
        /// `Some(ε)` trains the paper's `−ln(p + ε)` form instead of `−ln p`.
        epsilon: Option<f64>,
    },
    /// A linear head with squared loss (RegNet).
    Linear {
        /// Output dimension.
        d: usize,
    },
}

impl Head {
    /// Columns of the head layer.
    pub fn width(&self) -> usize {
        match *self {
            Head::Mixture { k, d, .. } => k * (1 + 2 * d),
            Head::Linear { d } => d,
        }
    }

    /// Output dimension D.
    pub fn outputs(&self) -> usize {
        match *self {
            Head::Mixture { d, .. } | Head::Linear { d } => d,
        }
    }
}
