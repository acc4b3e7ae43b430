//! Statistics across seeds, after Agarwal et al. (2021, rliable) and the rank methods of
//! Hollander & Wolfe: what one set of runs scores ([`describe`]), BCa bootstrap intervals of any
//! of it ([`bootstrap`]), how two sets compare, unpaired ([`improvement`]: `P(X > Y)` and its
//! permutation test) and by rank ([`rank`]: the signed-rank test and the median of paired
//! differences with the sign test's interval; the two-sample Hodges–Lehmann shift), how large a shift the seeds can see ([`power`]), and Holm's
//! correction of a family of tests ([`mod@holm`]). Every random draw comes from a named stream of a
//! fixed seed, so every report is reproducible; every statistic is tested against a value
//! computed outside this code (scipy, an enumeration, or by hand).

pub mod bootstrap;
pub mod describe;
pub mod holm;
pub mod improvement;
pub mod power;
pub mod rank;

pub use bootstrap::{RESAMPLES, bca_ci, bca_ci_of, bca_interval};
pub use describe::{iqm, lower_fence, mean, median, quantile, robust_sd};
pub use holm::holm;
pub use improvement::{permutation_p_value, probability_of_improvement, probability_of_improvement_ci};
pub use power::{MDE_ALPHA, MDE_POWER, minimum_detectable_paired, minimum_detectable_unpaired};
pub use rank::{Shift, SignedRank, hodges_lehmann, median_difference, signed_rank};
