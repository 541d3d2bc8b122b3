//! The integer network behind the integer tick: the MAP heading (and
//! acceleration) in Q16.16 and the summed variances in Q32, straight from
//! [`QNetwork::evaluate`], with no conversion to float.

use crate::policy::Family;
use mdn_core::fixed::{QNetwork, QScratch};

/// What the integer tick needs from one inference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QInference {
    /// `(cos θ, sin θ)` of the MAP component's desired heading, Q16.16.
    pub heading: [i32; 2],
    /// The speed-aware family's MAP acceleration [m/s²], Q16.16.
    pub accel: Option<i32>,
    /// Explained, unexplained and total variance summed over the outputs,
    /// Q32 raw units² (`u64`, saturating).
    pub variances: [u64; 3],
}

/// A network the integer tick can drive with: Q16.16 features in, a
/// [`QInference`] out. Implemented for [`QNetwork`] of the two families'
/// shapes (7 → D = 2, 10 → D = 3); other shapes fail to compile.
pub trait QPolicyNet {
    /// The network's scratch memory.
    type Scratch;
    /// A fresh scratch.
    fn scratch() -> Self::Scratch;
    /// One inference on the first `IN` of `features`; `None` if there are
    /// fewer.
    fn infer(&self, features: &[i32], scratch: &mut Self::Scratch) -> Option<QInference>;
}

impl<const IN: usize, const H1: usize, const H2: usize, const K: usize, const D: usize> QPolicyNet
    for QNetwork<IN, H1, H2, K, D>
{
    type Scratch = QScratch<H1, H2>;

    fn scratch() -> Self::Scratch {
        QScratch::new()
    }

    fn infer(&self, features: &[i32], scratch: &mut Self::Scratch) -> Option<QInference> {
        let () = Family::<IN, D>::CHECK;
        let x: &[i32; IN] = features.get(..IN)?.try_into().ok()?;
        let p = self.evaluate(x, scratch);
        let map = p.map_prediction();
        Some(QInference {
            heading: [*map.first()?, *map.get(1)?],
            accel: map.get(2).copied(),
            variances: [p.explained_sum(), p.unexplained_sum(), p.total_sum()],
        })
    }
}
