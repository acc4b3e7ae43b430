//! The names runs record for the schedules (`metadata.schedule`, `config.toml`, directory
//! names), listed once: acc-train's `Schedule` writes and parses them, and the tables that pick
//! schedules by name (the paper's columns, its ordered pairs) name these constants.

/// Easy → medium → difficult.
pub const CURRICULUM: &str = "curriculum";
/// Difficult → medium → easy.
pub const ANTI: &str = "anti";
/// Difficult only.
pub const BASELINE: &str = "baseline";
/// A level drawn uniformly for every episode.
pub const MIXED: &str = "mixed";
/// A teacher picks the level of every episode.
pub const ADAPTIVE: &str = "adaptive";

/// The paper's three schedules, in the column order of its tables.
pub const PAPER: [&str; 3] = [CURRICULUM, ANTI, BASELINE];
