//! The `mdn-core` model kind of a trained network (its name is
//! [`ModelKind::name`]).

use crate::model::{Arch, Head};
use mdn_core::blob::ModelKind;

/// The `mdn-core` kind of a network `arch` trained with dropout keep
/// probability `dropout_keep` (`None`: no dropout).
pub fn kind_of_arch(arch: &Arch, dropout_keep: Option<f64>) -> ModelKind {
    match arch.head {
        Head::Linear { .. } => ModelKind::RegNet,
        Head::Mixture { .. } if dropout_keep.is_some() => ModelKind::McDropout,
        Head::Mixture { k: 1, .. } => ModelKind::DensityNet,
        Head::Mixture { .. } => ModelKind::Mdn,
    }
}
