//! What a C controller drives with: the paper's network alone, the network
//! with its feature density (the novelty gate's score), or an ensemble of
//! [`UALFD_ENSEMBLE_MEMBERS`] networks; f32 ([`Policy`]) and integer
//! ([`QPolicy`]). Each holds references to storages the caller keeps, so
//! the controller holds it by value ([`ualfd_controller::Controller::new_owned`]).

use crate::paper::{Density, Net, QDensity, QNet};
use mdn_core::fixed::QScratch;
use mdn_core::Scratch;
use ualfd_controller::{Ensemble, Inference, InferenceError, PolicyNet, WithNovelty};

/// Members of the C API's ensemble: the studies' M.
pub const UALFD_ENSEMBLE_MEMBERS: usize = 5;

/// An f32 policy for the C controller.
#[derive(Clone, Copy)]
pub enum Policy {
    /// The network alone (the paper's gates).
    Network(&'static Net),
    /// The network and its feature density (also the novelty gate).
    WithDensity(WithNovelty<&'static Net, &'static Density>),
    /// The ensemble: the first member steers, the explained variance is the
    /// members' disagreement.
    Ensemble(Ensemble<&'static Net, UALFD_ENSEMBLE_MEMBERS>),
}

impl PolicyNet<f32> for Policy {
    type Scratch = Scratch<256, 256>;

    fn scratch() -> Self::Scratch {
        Scratch::new()
    }

    fn infer(&self, features: &[f32], scratch: &mut Self::Scratch) -> Result<Inference, InferenceError> {
        match self {
            Policy::Network(n) => n.infer(features, scratch),
            Policy::WithDensity(n) => outlined(n, features, scratch),
            Policy::Ensemble(e) => outlined(e, features, scratch),
        }
    }
}

/// An integer policy for the integer C controller (Q16.16 features, Q32
/// variances and novelty score).
#[derive(Clone, Copy)]
pub enum QPolicy {
    /// The fixed-point network alone.
    Network(&'static QNet),
    /// The network and its integer feature density.
    WithDensity(WithNovelty<&'static QNet, &'static QDensity>),
    /// The ensemble of fixed-point networks.
    Ensemble(Ensemble<&'static QNet, UALFD_ENSEMBLE_MEMBERS>),
}

impl PolicyNet<i32> for QPolicy {
    type Scratch = QScratch<256, 256>;

    fn scratch() -> Self::Scratch {
        QScratch::new()
    }

    fn infer(&self, features: &[i32], scratch: &mut Self::Scratch) -> Result<Inference<i32>, InferenceError> {
        match self {
            QPolicy::Network(n) => n.infer(features, scratch),
            QPolicy::WithDensity(n) => outlined(n, features, scratch),
            QPolicy::Ensemble(e) => outlined(e, features, scratch),
        }
    }
}

/// `p.infer`, in a frame of its own: the density's and the ensemble's
/// locals then cost stack only in the ticks that run them, not in every
/// tick of a controller on the network alone (inlined into one match, they
/// had raised its painted stack by 570 B in f32 and 890 B in integers).
#[inline(never)]
fn outlined<S: ualfd_controller::Scalar, P: PolicyNet<S>>(
    p: &P,
    features: &[S],
    scratch: &mut P::Scratch,
) -> Result<Inference<S>, InferenceError> {
    p.infer(features, scratch)
}
