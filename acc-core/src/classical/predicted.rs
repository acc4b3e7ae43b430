//! The constant-time-headway law on a predicted lead speed: a bank of exponential filters of the
//! lead readings and a linear prediction of the coming step's lead speed from them.

use super::Cth;
use crate::{dynamics::Observation, lead_filters::LeadFilters};

/// What the predictor reads: the newest lead reading, then the three filters of the
/// [lead-speed filter bank](crate::lead_filters) (memories of about 2, 4 and 8 steps).
pub type Features = [f32; 4];

/// A linear prediction of the coming step's lead speed (m/s) from [`Features`]:
/// `bias + Σ weights[i] · features[i]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Predictor {
    /// The weight of each feature (dimensionless).
    pub weights: Features,
    /// The constant term (m/s).
    pub bias: f32,
}

impl Predictor {
    /// The prediction for `features`.
    pub fn predict(&self, features: Features) -> f32 {
        let mut p = self.bias;
        for (w, x) in self.weights.iter().zip(features) {
            p += w * x;
        }
        p
    }

    /// The least-squares predictor of `target` from `features` over `samples`: the normal
    /// equations accumulated in `f64` and solved by Gaussian elimination with partial pivoting,
    /// written out so that the fit is the same bits on every machine (a library's run-time SIMD
    /// dispatch could change the last bits, and the reports that quote it must regenerate
    /// byte-identical). `None` when the samples do not determine the five coefficients.
    pub fn fit(samples: impl IntoIterator<Item = (Features, f32)>) -> Option<Predictor> {
        const N: usize = 5;
        // The augmented normal equations [XᵀX | Xᵀy], the regressors being the features and 1.
        let mut m = [[0.0f64; N + 1]; N];
        for (features, target) in samples {
            let mut x = [1.0f64; N];
            for (xi, f) in x.iter_mut().zip(features) {
                *xi = f64::from(f);
            }
            for (row, &xi) in m.iter_mut().zip(&x) {
                for (cell, &xj) in row.iter_mut().zip(&x) {
                    *cell += xi * xj;
                }
                row[N] += xi * f64::from(target);
            }
        }
        for col in 0..N {
            let pivot = (col..N).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
            if m[pivot][col].abs() < 1e-9 {
                return None;
            }
            m.swap(col, pivot);
            for row in 0..N {
                if row != col {
                    let factor = m[row][col] / m[col][col];
                    let pivot_row = m[col];
                    for (cell, p) in m[row].iter_mut().zip(pivot_row).skip(col) {
                        *cell -= factor * p;
                    }
                }
            }
        }
        let coefficient = |i: usize| (m[i][N] / m[i][i]) as f32;
        Some(Predictor { weights: [0, 1, 2, 3].map(coefficient), bias: coefficient(4) })
    }
}

/// [`Cth`] on a [`Predictor`]'s lead speed for the coming step, its [`Features`] kept from the
/// readings so far (the first reading starts every filter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictedCth {
    /// The law.
    pub cth: Cth,
    /// The lead-speed prediction the law is given.
    pub predictor: Predictor,
    filters: Option<LeadFilters<f32>>,
}

impl Default for PredictedCth {
    /// Tuned (see the [module docs](super)): the predictor fitted by least squares on the tuning
    /// seed's test sequence against its noise-free lead speed of the coming step (weights 0.227,
    /// −1.700, 4.410, −2.355 on the reading and the 2-, 4- and 8-step filters, 4.178 m/s
    /// constant: a phase-advancing blend that shrinks towards the profiles' 10 m/s), then the
    /// law's gains by the same grid search as the others: `k1 = 0.05 1/s²`, `k2 = 0.6 1/s`,
    /// `h = 1 s`, `s0 = 7.5 m`. On the tuning seed it scores −0.4930 against the plain law's
    /// −0.5150 and the oracle's −0.4394.
    fn default() -> Self {
        PredictedCth::new(
            Cth { k_gap: 0.05, k_speed: 0.6, standstill_gap: 7.5, time_headway: 1.0 },
            Predictor { weights: [0.22748505, -1.6997906, 4.4096584, -2.3546746], bias: 4.1780634 },
        )
    }
}

impl PredictedCth {
    /// The law `cth` on `predictor`, before any reading.
    pub fn new(cth: Cth, predictor: Predictor) -> Self {
        PredictedCth { cth, predictor, filters: None }
    }

    /// Updates the filters with the lead reading `v_lead` and returns the features.
    pub fn observe(&mut self, v_lead: f32) -> Features {
        let filters = match self.filters {
            None => LeadFilters::start(v_lead),
            Some(mut f) => {
                f.update(v_lead);
                f
            }
        };
        self.filters = Some(filters);
        let [f2, f4, f8] = filters.values();
        [v_lead, f2, f4, f8]
    }

    /// Updates the filters with the reading and returns the acceleration.
    pub fn accel(&mut self, [v, v_lead, d]: Observation) -> f32 {
        let features = self.observe(v_lead);
        self.cth.law(v, self.predictor.predict(features), d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filters_start_at_the_first_reading_and_smooth_after() {
        let mut c = PredictedCth::default();
        assert_eq!(c.observe(8.0), [8.0; 4]);
        assert_eq!(c.observe(16.0), [16.0, 12.0, 10.0, 9.0]);
    }

    #[test]
    fn the_fit_recovers_an_exact_linear_relation_and_refuses_too_few_samples() {
        let truth = Predictor { weights: [0.5, -0.25, 2.0, 0.125], bias: 1.5 };
        let samples = (0..40u8).map(|i| {
            let x = f32::from(i);
            let features = [x, (x * 7.0) % 5.0, (x * x) % 11.0, (x * 3.0) % 7.0];
            (features, truth.predict(features))
        });
        let fit = Predictor::fit(samples).unwrap();
        for (w, t) in fit.weights.iter().chain([&fit.bias]).zip(truth.weights.iter().chain([&truth.bias])) {
            assert!((w - t).abs() < 1e-4, "{fit:?}");
        }
        // Four samples cannot determine five coefficients; nor can constant features.
        assert_eq!(Predictor::fit((0..4u8).map(|i| ([f32::from(i); 4], 0.0))), None);
        assert_eq!(Predictor::fit((0..40).map(|_| ([1.0; 4], 0.0))), None);
    }
}
