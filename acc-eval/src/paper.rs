//! The paper's Tables I–IV (Curriculum, Anti-Curriculum, Baseline), copied from the paper for
//! side-by-side reports. Its "Max Jerk" row is the largest |jerk|; its "Mean Jerk" is signed.

use acc_core::metrics::Segment;
use acc_host::rows::{self, Row};

/// The paper's rows, in the order of the values below (the first eleven of [`acc_host::rows::ROWS`]).
pub const ROWS: [&Row; 11] = [
    &rows::AVG_REWARD,
    &rows::MAE,
    &rows::RMSE,
    &rows::R2,
    &rows::MEAN_DISTANCE,
    &rows::SAFE_ZONE,
    &rows::MIN_DISTANCE,
    &rows::MAX_DISTANCE,
    &rows::MEAN_JERK,
    &rows::MAX_JERK,
    &rows::JERK_VARIANCE,
];

/// `[curriculum, anti, baseline]` per row of [`ROWS`], for one segment.
pub fn table(seg: Segment) -> [[f64; 3]; 11] {
    match seg {
        Segment::Easy => [
            [-0.147, -0.126, -0.103],
            [0.129, 0.117, 0.107],
            [0.364, 0.370, 0.316],
            [-0.174, -0.181, 0.113],
            [13.942, 8.647, 23.868],
            [100.0, 100.0, 100.0],
            [6.356, 5.589, 8.036],
            [14.590, 9.198, 24.738],
            [-0.000, -0.000, -0.000],
            [2.379, 1.840, 1.244],
            [0.076, 0.040, 0.003],
        ],
        Segment::Medium => [
            [-0.601, -0.615, -0.457],
            [0.501, 0.532, 0.437],
            [0.630, 0.662, 0.548],
            [0.459, 0.424, 0.582],
            [14.141, 8.855, 24.196],
            [100.0, 100.0, 100.0],
            [11.069, 6.764, 20.474],
            [16.757, 11.289, 28.149],
            [0.000, 0.000, -0.000],
            [3.001, 2.557, 0.922],
            [0.914, 0.605, 0.041],
        ],
        Segment::Difficult => [
            [-1.247, -1.228, -1.929],
            [1.060, 0.988, 0.977],
            [1.330, 1.242, 1.221],
            [0.675, 0.709, 0.728],
            [14.230, 9.022, 24.413],
            [100.0, 98.1, 80.2],
            [6.838, 3.271, 14.294],
            [20.994, 14.846, 34.941],
            [0.000, 0.000, 0.000],
            [3.888, 3.834, 2.125],
            [2.977, 1.810, 0.358],
        ],
        Segment::Overall => [
            [-0.665, -0.656, -0.830],
            [0.564, 0.546, 0.507],
            [0.875, 0.840, 0.794],
            [0.635, 0.657, 0.700],
            [14.105, 8.841, 24.159],
            [100.0, 99.4, 93.4],
            [6.356, 3.271, 8.036],
            [20.994, 14.846, 34.941],
            [0.000, 0.000, 0.000],
            [3.888, 3.834, 2.125],
            [1.322, 0.818, 0.134],
        ],
    }
}

/// The column of a schedule name in [`table`], if the paper has it.
pub fn column(schedule: &str) -> Option<usize> {
    acc_host::schedule_names::PAPER.iter().position(|s| *s == schedule)
}
