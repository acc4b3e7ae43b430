//! Error-feedback rounding's statistics (acc-core's [`Feedback`](acc_core::quant::Feedback)):
//! each layer's input covariance over the calibration observations, and from it the upper
//! Cholesky factor of its damped inverse.

use acc_core::{policy::Actor, quant::calibrate::hidden};

/// A layer input's sums over the calibration observations: of the values and of their outer
/// products (row-major).
#[derive(Debug, Clone)]
struct Sums {
    sum: Vec<f64>,
    outer: Vec<f64>,
}

impl Sums {
    fn new(n: usize) -> Self {
        Sums { sum: vec![0.0; n], outer: vec![0.0; n * n] }
    }

    fn add(&mut self, x: &[f32]) {
        let n = self.sum.len();
        for (i, &xi) in x.iter().enumerate() {
            let xi = xi as f64;
            self.sum[i] += xi;
            if xi != 0.0 {
                for (o, &xj) in self.outer[i * n..(i + 1) * n].iter_mut().zip(x) {
                    *o += xi * xj as f64;
                }
            }
        }
    }

    /// The damped covariance's inverse, factored (see [`factor`]).
    fn factor(&self, count: u64) -> Vec<f64> {
        let (n, k) = (self.sum.len(), count.max(1) as f64);
        let mut c: Vec<f64> =
            (0..n * n).map(|ij| self.outer[ij] / k - self.sum[ij / n] * self.sum[ij % n] / k / k).collect();
        factor(&mut c, n);
        c
    }
}

/// The covariances of a policy's three layer inputs, gathered as its calibration rollouts go.
#[derive(Debug, Clone)]
pub struct Moments {
    layers: [Sums; 3],
    count: u64,
}

impl Moments {
    /// Empty sums for a policy of `IN` inputs and hidden widths `H1`, `H2`.
    pub fn new<const H1: usize, const H2: usize, const IN: usize>() -> Self {
        Moments { layers: [Sums::new(IN), Sums::new(H1), Sums::new(H2)], count: 0 }
    }

    /// Adds the layer inputs of `m` at the input `x`.
    pub fn observe<const H1: usize, const H2: usize, const IN: usize>(&mut self, m: &Actor<H1, H2, IN>, x: &[f32; IN]) {
        let (h1, h2) = hidden(m, x);
        self.layers[0].add(x);
        self.layers[1].add(&h1);
        self.layers[2].add(&h2);
        self.count += 1;
    }

    /// The three layers' factors, in the order of [`Feedback`](acc_core::quant::Feedback)'s fields.
    pub fn factors(&self) -> [Vec<f64>; 3] {
        self.layers.each_ref().map(|l| l.factor(self.count))
    }
}

/// The share of the mean variance added to every input's variance before inverting (GPTQ's
/// damping): it keeps the inverse finite where inputs are collinear (a speed and its filter) or
/// never move (a unit the ReLU never opens).
pub const DAMPING: f64 = 0.01;

/// Replaces the covariance `c` (`n × n`, row-major, symmetric) by the upper Cholesky factor `U`
/// of its damped inverse, `Uᵀ U = (c + λ I)⁻¹`, zero below the diagonal.
pub fn factor(c: &mut [f64], n: usize) {
    let mean = (0..n).map(|i| c[i * n + i]).sum::<f64>() / n.max(1) as f64;
    let lambda = if mean > 0.0 { DAMPING * mean } else { 1.0 };
    for i in 0..n {
        c[i * n + i] += lambda;
    }
    cholesky_lower(c, n);
    invert_lower(c, n);
    // c = L⁻¹ (lower); the inverse is L⁻ᵀ L⁻¹.
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (i..n).map(|k| c[k * n + i] * c[k * n + j]).sum();
            inv[i * n + j] = s;
            inv[j * n + i] = s;
        }
    }
    cholesky_lower(&mut inv, n);
    // inv = M (lower), M Mᵀ = C⁻¹; U = Mᵀ.
    for i in 0..n {
        for j in 0..n {
            c[i * n + j] = if j >= i { inv[j * n + i] } else { 0.0 };
        }
    }
}

/// In place: the lower Cholesky factor of the symmetric positive definite `a` (upper part zeroed).
fn cholesky_lower(a: &mut [f64], n: usize) {
    for j in 0..n {
        let d = a[j * n + j] - (0..j).map(|k| a[j * n + k] * a[j * n + k]).sum::<f64>();
        let d = d.max(f64::MIN_POSITIVE).sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let s = a[i * n + j] - (0..j).map(|k| a[i * n + k] * a[j * n + k]).sum::<f64>();
            a[i * n + j] = s / d;
        }
        for i in 0..j {
            a[i * n + j] = 0.0;
        }
    }
}

/// In place: the inverse of the lower triangular `l`.
fn invert_lower(l: &mut [f64], n: usize) {
    for j in 0..n {
        l[j * n + j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            let s: f64 = (j..i).map(|k| l[i * n + k] * l[k * n + j]).sum();
            l[i * n + j] = -s / l[i * n + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_inverts_the_damped_covariance() {
        let n = 3;
        let c = vec![4.0, 2.0, 0.6, 2.0, 2.0, 0.5, 0.6, 0.5, 3.0];
        let mut u = c.clone();
        factor(&mut u, n);
        let lambda = DAMPING * 3.0;
        for i in 0..n {
            for j in 0..n {
                // (Uᵀ U) (c + λI) = I
                let p: f64 = (0..n)
                    .map(|k| {
                        let utu: f64 = (0..n).map(|m| u[m * n + i] * u[m * n + k]).sum();
                        utu * (c[k * n + j] + if k == j { lambda } else { 0.0 })
                    })
                    .sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12, "{i} {j}: {p}");
                if j < i {
                    assert_eq!(u[i * n + j], 0.0);
                }
            }
        }
    }
}
