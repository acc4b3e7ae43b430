//! The dense layer's forward and backward passes on preallocated buffers.
//!
//! Activations and their gradients are column-major `[batch × width]` (one column per unit, so a
//! bias and a ReLU mask apply along a contiguous column); weights are burn's `weight[in][out]`
//! row-major, viewed in place. The matrix products are faer's `matmul` on one thread (the `gemm`
//! crate's kernels, as in burn's flex backend), writing into the output buffer directly, or
//! plain loops in a fixed order ([`Kernel::Portable`]).

use faer::{Accum, MatMut, MatRef, Par, linalg::matmul::matmul};

use crate::layout::Dense;

/// How the matrix products are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// faer's `matmul` (the `gemm` crate): fast; its blocking, and so its order of sums, is chosen
    /// at run time from the CPU and its caches.
    Gemm,
    /// Plain loops, every dot product summed in index order with separate multiplies and adds:
    /// the same bits on every IEEE-754 machine, several times slower.
    Portable,
}

/// A column-major `[rows × cols]` view of `v`.
fn view(v: &[f32], rows: usize, cols: usize) -> MatRef<'_, f32> {
    MatRef::from_column_major_slice(&v[..rows * cols], rows, cols)
}

fn view_mut(v: &mut [f32], rows: usize, cols: usize) -> MatMut<'_, f32> {
    MatMut::from_column_major_slice_mut(&mut v[..rows * cols], rows, cols)
}

fn weight<'a>(p: &'a [f32], l: &Dense) -> MatRef<'a, f32> {
    MatRef::from_row_major_slice(&p[l.weight()], l.d_in, l.d_out)
}

/// `Σ_i a_i b_i` in index order.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).fold(0.0, |acc, (&x, &y)| acc + x * y)
}

impl Kernel {
    /// `out = x · W + b`, then `max(·, 0)` when `relu`: `x` is `[n × d_in]`, `out` `[n × d_out]`.
    pub fn forward(self, x: &[f32], n: usize, p: &[f32], l: &Dense, out: &mut [f32], relu: bool) {
        let out = &mut out[..n * l.d_out];
        match self {
            Kernel::Gemm => {
                matmul(view_mut(out, n, l.d_out), Accum::Replace, view(x, n, l.d_in), weight(p, l), 1.0, Par::Seq)
            }
            Kernel::Portable => {
                let w = &p[l.weight()];
                for (o, col) in out.chunks_exact_mut(n).enumerate() {
                    col.fill(0.0);
                    for (i, xi) in x[..n * l.d_in].chunks_exact(n).enumerate() {
                        let wio = w[i * l.d_out + o];
                        col.iter_mut().zip(xi).for_each(|(z, &xv)| *z += xv * wio);
                    }
                }
            }
        }
        for (col, &b) in out.chunks_exact_mut(n).zip(&p[l.bias()]) {
            if relu {
                col.iter_mut().for_each(|z| *z = (*z + b).max(0.0));
            } else {
                col.iter_mut().for_each(|z| *z += b);
            }
        }
    }

    /// The parameter gradients of a layer whose output gradient is `dz` (`[n × d_out]`, after
    /// the activation's backward) and whose input was `x` (`[n × d_in]`): `∂W = xᵀ · dz` and
    /// `∂b = Σ_rows dz`, written (not added) into `g` at the layer's place.
    pub fn param_grads(self, x: &[f32], n: usize, dz: &[f32], l: &Dense, g: &mut [f32]) {
        match self {
            Kernel::Gemm => {
                let dw = MatMut::from_row_major_slice_mut(&mut g[l.weight()], l.d_in, l.d_out);
                matmul(dw, Accum::Replace, view(x, n, l.d_in).transpose(), view(dz, n, l.d_out), 1.0, Par::Seq);
            }
            Kernel::Portable => {
                for (i, xi) in x[..n * l.d_in].chunks_exact(n).enumerate() {
                    for (o, dzo) in dz[..n * l.d_out].chunks_exact(n).enumerate() {
                        g[l.w + i * l.d_out + o] = dot(xi, dzo);
                    }
                }
            }
        }
        for (gb, col) in g[l.bias()].iter_mut().zip(dz.chunks_exact(n)) {
            *gb = sum(col);
        }
    }

    /// The input gradient `dx = dz · Wᵀ` (`[n × d_in]`).
    pub fn input_grad(self, dz: &[f32], n: usize, p: &[f32], l: &Dense, dx: &mut [f32]) {
        match self {
            Kernel::Gemm => matmul(
                view_mut(dx, n, l.d_in),
                Accum::Replace,
                view(dz, n, l.d_out),
                weight(p, l).transpose(),
                1.0,
                Par::Seq,
            ),
            Kernel::Portable => {
                let w = &p[l.weight()];
                for (i, col) in dx[..n * l.d_in].chunks_exact_mut(n).enumerate() {
                    col.fill(0.0);
                    for (o, dzo) in dz[..n * l.d_out].chunks_exact(n).enumerate() {
                        let wio = w[i * l.d_out + o];
                        col.iter_mut().zip(dzo).for_each(|(d, &g)| *d += g * wio);
                    }
                }
            }
        }
    }

    /// The gradient with respect to one input column `i` only: `dx_i = dz · W[i, :]ᵀ` (`[n]`), a
    /// matrix-vector product instead of the whole input gradient.
    pub fn input_column_grad(self, dz: &[f32], n: usize, p: &[f32], l: &Dense, i: usize, dx: &mut [f32]) {
        let row = &p[l.w + i * l.d_out..l.w + (i + 1) * l.d_out];
        match self {
            Kernel::Gemm => {
                let dx = MatMut::from_column_major_slice_mut(&mut dx[..n], n, 1);
                let row = MatRef::from_column_major_slice(row, l.d_out, 1);
                matmul(dx, Accum::Replace, view(dz, n, l.d_out), row, 1.0, Par::Seq);
            }
            Kernel::Portable => {
                let dx = &mut dx[..n];
                dx.fill(0.0);
                for (dzo, &wio) in dz[..n * l.d_out].chunks_exact(n).zip(row) {
                    dx.iter_mut().zip(dzo).for_each(|(d, &g)| *d += g * wio);
                }
            }
        }
    }
}

/// Zeroes the entries of `grad` whose unit was inactive (`activation ≤ 0`): ReLU's backward.
pub fn relu_mask(grad: &mut [f32], activation: &[f32]) {
    for (g, &a) in grad.iter_mut().zip(activation) {
        // A select, not a branch: it vectorises.
        *g = if a > 0.0 { *g } else { 0.0 };
    }
}

/// `Σ v` in eight interleaved partial sums (so it vectorises; a strict left-to-right float sum
/// cannot), then the partials pairwise: a fixed order, the same bits everywhere.
pub fn sum(v: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let mut chunks = v.chunks_exact(8);
    for c in &mut chunks {
        for (l, &x) in lanes.iter_mut().zip(c) {
            *l += x;
        }
    }
    let tail: f32 = chunks.remainder().iter().sum();
    let [a, b, c, d, e, f, g, h] = lanes;
    ((a + b) + (c + d)) + ((e + f) + (g + h)) + tail
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::NetLayout;

    /// A 2→3 layer on a batch of 2, every product by hand, with both kernels.
    #[test]
    fn forward_and_backward_by_hand() {
        for k in [Kernel::Gemm, Kernel::Portable] {
            by_hand(k);
        }
    }

    fn by_hand(k: Kernel) {
        let l = NetLayout::default().dense(2, 3);
        // weight[in][out] = [[1, 2, 3], [4, 5, 6]], bias [0.5, -100, 0]
        let p = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.5, -100.0, 0.0];
        // x rows: [1, 0], [0, 1] (column-major: x[:,0] = [1, 0], x[:,1] = [0, 1])
        let x = [1.0, 0.0, 0.0, 1.0];
        let mut out = [0.0; 6];
        k.forward(&x, 2, &p, &l, &mut out, true);
        // row 0: [1.5, 0 (2-100 < 0), 3]; row 1: [4.5, 0, 6]; column-major
        assert_eq!(out, [1.5, 4.5, 0.0, 0.0, 3.0, 6.0]);
        let mut dz = [1.0, 2.0, 1.0, 1.0, -1.0, 0.5];
        relu_mask(&mut dz, &out);
        assert_eq!(dz, [1.0, 2.0, 0.0, 0.0, -1.0, 0.5]);
        let mut g = [0.0; 9];
        k.param_grads(&x, 2, &dz, &l, &mut g);
        // ∂W[i][o] = Σ_k x[k][i] dz[k][o]: i = 0 → row 0 of dz, i = 1 → row 1
        assert_eq!(g, [1.0, 0.0, -1.0, 2.0, 0.0, 0.5, 3.0, 0.0, -0.5]);
        let mut dx = [0.0; 4];
        k.input_grad(&dz, 2, &p, &l, &mut dx);
        // dx[k][i] = Σ_o dz[k][o] W[i][o]: row 0 = [1 - 3, 4 - 6], row 1 = [2 + 1.5, 8 + 3]
        assert_eq!(dx, [-2.0, 3.5, -2.0, 11.0]);
        let mut col = [0.0; 2];
        k.input_column_grad(&dz, 2, &p, &l, 1, &mut col);
        assert_eq!(col, [-2.0, 11.0]);
        let v: Vec<f32> = (1..=19).map(|x| x as f32).collect();
        assert_eq!(sum(&v), 190.0);
    }
}
