//! The network: `input → tanh(H1) → tanh(H2) → head`, batch-major (one row
//! per sample), with its forward and backward passes.
//!
//! Weights are stored input-major, `w[(j, i)]` = weight from input `j` to
//! output `i`, so a layer is `Z = A·W + 1·b` — the logical layout of
//! `mdn-core` (which tiles it in memory).

pub use crate::head::Head;
use crate::loss;
use crate::scalar::Scalar;
use nalgebra::DMatrix;
use rand::Rng;

/// Sizes and head of a network.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arch {
    /// Input features.
    pub input: usize,
    /// Hidden layer widths.
    pub hidden: [usize; 2],
    /// The head.
    pub head: Head,
}

/// The six parameter blocks: `w1, b1, w2, b2, w3, b3` (biases are 1 × n).
#[derive(Clone, Debug, PartialEq)]
pub struct Params<T: Scalar> {
    /// The blocks, in the order of [`Params::NAMES`].
    pub blocks: [DMatrix<T>; 6],
}

impl<T: Scalar> Params<T> {
    /// Block names.
    pub const NAMES: [&'static str; 6] = ["w1", "b1", "w2", "b2", "w3", "b3"];

    /// All-zero parameters of `arch`'s shapes.
    pub fn zeros(arch: &Arch) -> Self {
        let [h1, h2] = arch.hidden;
        let o = arch.head.width();
        Params {
            blocks: [
                DMatrix::zeros(arch.input, h1),
                DMatrix::zeros(1, h1),
                DMatrix::zeros(h1, h2),
                DMatrix::zeros(1, h2),
                DMatrix::zeros(h2, o),
                DMatrix::zeros(1, o),
            ],
        }
    }

    /// Xavier-uniform weights, zero biases.
    pub fn init(arch: &Arch, rng: &mut impl Rng) -> Self {
        let mut p = Self::zeros(arch);
        for w in p.blocks.iter_mut().step_by(2) {
            let (fan_in, fan_out) = w.shape();
            let a = (6.0 / (fan_in + fan_out) as f64).sqrt();
            w.iter_mut().for_each(|v| *v = T::c(rng.random_range(-a..a)));
        }
        p
    }

    /// Converts every block to another float type.
    pub fn cast<U: Scalar>(&self) -> Params<U> {
        Params { blocks: self.blocks.clone().map(|b| b.map(|v| U::c(v.f64()))) }
    }

    /// Sum of squared weights (biases excluded), for L2 weight decay.
    pub fn weight_norm2(&self) -> T {
        self.blocks
            .iter()
            .step_by(2)
            .map(|w| w.as_slice().iter().fold(T::zero(), |a, &v| a + v * v))
            .fold(T::zero(), |a, b| a + b)
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.blocks.iter().map(|b| b.len()).sum()
    }

    /// `true` if there are no parameters.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Preallocated activations and gradients for batches of up to `rows` rows,
/// so the training loop allocates nothing per minibatch.
pub struct Workspace<T: Scalar> {
    /// Inputs (normalised), `rows × input`.
    pub x: DMatrix<T>,
    /// Targets (normalised), `rows × D`.
    pub y: DMatrix<T>,
    a1: DMatrix<T>,
    a1d: DMatrix<T>,
    m1: DMatrix<T>,
    a2: DMatrix<T>,
    a2d: DMatrix<T>,
    m2: DMatrix<T>,
    /// Head outputs, `rows × head width`.
    pub out: DMatrix<T>,
    d_out: DMatrix<T>,
    d_a2: DMatrix<T>,
    d_a1: DMatrix<T>,
    /// Gradients of the last [`forward_backward`].
    pub grad: Params<T>,
    dropout: bool,
    loss_buf: Vec<f64>,
}

impl<T: Scalar> Workspace<T> {
    /// Buffers for `rows` rows of `arch`.
    pub fn new(arch: &Arch, rows: usize) -> Self {
        let [h1, h2] = arch.hidden;
        let o = arch.head.width();
        let z = |c| DMatrix::zeros(rows, c);
        Workspace {
            x: z(arch.input),
            y: z(arch.head.outputs()),
            a1: z(h1),
            a1d: z(h1),
            m1: z(h1),
            a2: z(h2),
            a2d: z(h2),
            m2: z(h2),
            out: z(o),
            d_out: z(o),
            d_a2: z(h2),
            d_a1: z(h1),
            grad: Params::zeros(arch),
            dropout: false,
            loss_buf: Vec::new(),
        }
    }

    /// Rows this workspace holds.
    pub fn rows(&self) -> usize {
        self.x.nrows()
    }

    /// Draws fresh inverted-dropout masks (entries `1/keep` with probability
    /// `keep`, else 0) for the next forward pass; `None` turns dropout off.
    pub fn set_dropout(&mut self, keep: Option<f64>, rng: &mut impl Rng) {
        self.dropout = keep.is_some();
        if let Some(keep) = keep {
            let scale = T::c(1.0 / keep);
            for m in [&mut self.m1, &mut self.m2] {
                m.iter_mut().for_each(|v| *v = if rng.random_bool(keep) { scale } else { T::zero() });
            }
        }
    }
}

fn add_bias_tanh<T: Scalar>(z: &mut DMatrix<T>, b: &DMatrix<T>, tanh: bool) {
    let rows = z.nrows().max(1);
    for (col, &bias) in z.as_mut_slice().chunks_exact_mut(rows).zip(b.as_slice()) {
        if tanh {
            col.iter_mut().for_each(|v| *v = (*v + bias).fast_tanh());
        } else {
            col.iter_mut().for_each(|v| *v += bias);
        }
    }
}

fn apply_mask<T: Scalar>(src: &DMatrix<T>, mask: &DMatrix<T>, on: bool, dst: &mut DMatrix<T>) {
    if on {
        for ((d, &s), &m) in dst.as_mut_slice().iter_mut().zip(src.as_slice()).zip(mask.as_slice()) {
            *d = s * m;
        }
    } else {
        dst.copy_from(src);
    }
}

/// Forward pass on `ws.x`; leaves the head outputs in `ws.out`.
pub fn forward<T: Scalar>(p: &Params<T>, ws: &mut Workspace<T>) {
    let [w1, b1, w2, b2, w3, b3] = &p.blocks;
    T::gemm(T::one(), &ws.x, false, w1, false, T::zero(), &mut ws.a1);
    add_bias_tanh(&mut ws.a1, b1, true);
    apply_mask(&ws.a1, &ws.m1, ws.dropout, &mut ws.a1d);
    T::gemm(T::one(), &ws.a1d, false, w2, false, T::zero(), &mut ws.a2);
    add_bias_tanh(&mut ws.a2, b2, true);
    apply_mask(&ws.a2, &ws.m2, ws.dropout, &mut ws.a2d);
    T::gemm(T::one(), &ws.a2d, false, w3, false, T::zero(), &mut ws.out);
    add_bias_tanh(&mut ws.out, b3, false);
}

/// Forward and backward pass: returns the mean loss over the rows plus
/// `weight_decay · Σ w²`, and leaves its gradient in `ws.grad`.
pub fn forward_backward<T: Scalar>(p: &Params<T>, head: &Head, weight_decay: f64, ws: &mut Workspace<T>) -> f64 {
    forward(p, ws);
    let data_loss = loss::loss_and_grad(head, &ws.out, &ws.y, Some(&mut ws.d_out), &mut ws.loss_buf);
    let [w1, _, w2, _, w3, _] = &p.blocks;
    let [g1, gb1, g2, gb2, g3, gb3] = &mut ws.grad.blocks;
    // Head layer.
    T::gemm(T::one(), &ws.a2d, true, &ws.d_out, false, T::zero(), g3);
    col_sums(&ws.d_out, gb3);
    T::gemm(T::one(), &ws.d_out, false, w3, true, T::zero(), &mut ws.d_a2);
    tanh_back(&mut ws.d_a2, &ws.a2, &ws.m2, ws.dropout);
    // Second layer.
    T::gemm(T::one(), &ws.a1d, true, &ws.d_a2, false, T::zero(), g2);
    col_sums(&ws.d_a2, gb2);
    T::gemm(T::one(), &ws.d_a2, false, w2, true, T::zero(), &mut ws.d_a1);
    tanh_back(&mut ws.d_a1, &ws.a1, &ws.m1, ws.dropout);
    // First layer.
    T::gemm(T::one(), &ws.x, true, &ws.d_a1, false, T::zero(), g1);
    col_sums(&ws.d_a1, gb1);
    let mut total = data_loss;
    if weight_decay > 0.0 {
        let wd = T::c(weight_decay);
        let two_wd = T::c(2.0) * wd;
        for (g, w) in [(g1, w1), (g2, w2), (g3, w3)] {
            g.as_mut_slice().iter_mut().zip(w.as_slice()).for_each(|(g, &w)| *g += two_wd * w);
        }
        total += weight_decay * p.weight_norm2().f64();
    }
    total
}

/// `d ← d ∘ mask ∘ (1 − a²)`: back through dropout and tanh (`a` = tanh output).
fn tanh_back<T: Scalar>(d: &mut DMatrix<T>, a: &DMatrix<T>, mask: &DMatrix<T>, dropout: bool) {
    let (d, a) = (d.as_mut_slice(), a.as_slice());
    if dropout {
        for ((d, &a), &m) in d.iter_mut().zip(a).zip(mask.as_slice()) {
            *d = *d * m * (T::one() - a * a);
        }
    } else {
        d.iter_mut().zip(a).for_each(|(d, &a)| *d *= T::one() - a * a);
    }
}

fn col_sums<T: Scalar>(m: &DMatrix<T>, out: &mut DMatrix<T>) {
    let rows = m.nrows().max(1);
    for (o, col) in out.as_mut_slice().iter_mut().zip(m.as_slice().chunks_exact(rows)) {
        *o = col.iter().fold(T::zero(), |a, &b| a + b);
    }
}
