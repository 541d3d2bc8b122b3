//! What the controller needs from its network each tick, for both of
//! mdn-core's evaluators: the f32 [`Network`] and the integer [`QNetwork`].

use mdn_core::fixed::{q16_from_f32, QNetwork, QScratch};
use mdn_core::{Network, Scratch};

/// The network's answer for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inference {
    /// `(cos θ, sin θ)` of the MAP component's heading.
    pub heading: [f32; 2],
    /// Explained, unexplained and total variance, summed over the outputs.
    pub variances: [f32; 3],
}

/// A policy network the [`super::Controller`] can run.
pub trait PolicyNet {
    /// Its caller-owned activation memory.
    type Scratch;
    /// Fresh scratch.
    fn scratch() -> Self::Scratch;
    /// One evaluation; `None` on an evaluator error.
    fn infer(&self, features: &[f32; 7], scratch: &mut Self::Scratch) -> Option<Inference>;
}

impl<const H1: usize, const H2: usize, const K: usize> PolicyNet for Network<7, H1, H2, K, 2> {
    type Scratch = Scratch<H1, H2>;

    fn scratch() -> Self::Scratch {
        Scratch::new()
    }

    fn infer(&self, features: &[f32; 7], scratch: &mut Self::Scratch) -> Option<Inference> {
        let p = self.evaluate(features, scratch).ok()?;
        let u = p.uncertainty;
        Some(Inference {
            heading: p.mixture.map_prediction(),
            variances: [u.explained_sum(), u.unexplained_sum(), u.total_sum()],
        })
    }
}

impl<const H1: usize, const H2: usize, const K: usize> PolicyNet for QNetwork<7, H1, H2, K, 2> {
    type Scratch = QScratch<H1, H2>;

    fn scratch() -> Self::Scratch {
        QScratch::new()
    }

    /// The integer network between two conversions: features to Q16.16 in,
    /// heading (Q16.16) and variances (Q32) back to f32 out.
    fn infer(&self, features: &[f32; 7], scratch: &mut Self::Scratch) -> Option<Inference> {
        let p = self.evaluate(&features.map(q16_from_f32), scratch);
        let q16 = |v: i32| v as f32 / 65536.0;
        let q32 = |v: u64| v as f32 / 4_294_967_296.0;
        Some(Inference {
            heading: p.map_prediction().map(q16),
            variances: [q32(p.explained_sum()), q32(p.unexplained_sum()), q32(p.total_sum())],
        })
    }
}
