//! The crate's one error type.

use core::fmt;

use crate::model::{NumberFormat, Shape};

/// Everything that data (an action, a profile, a model file) can get wrong in `acc-core`.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// The policy produced a NaN or infinite action; the environment refuses to step on it.
    NonFiniteAction,
    /// `step` was called after the episode had already been truncated.
    EpisodeOver,
    /// A lead profile (or a chunk of one) has no samples.
    EmptyProfile,
    /// A profile CSV is malformed; `line` is 1-based.
    Csv {
        /// 1-based line number in the text.
        line: usize,
        /// What is wrong on that line.
        kind: CsvErrorKind,
    },
    /// The model file ends before its header, payload or checksum is complete.
    Truncated,
    /// The model file does not start with the magic bytes `ACCP`.
    BadMagic,
    /// The model file's format version is not one this reader knows.
    UnsupportedVersion(u16),
    /// The CRC-32 stored in the file differs from the one computed over its bytes.
    BadCrc {
        /// The checksum the file claims.
        stored: u32,
        /// The checksum of the bytes actually read.
        computed: u32,
    },
    /// Bytes follow the checksum.
    TrailingBytes(usize),
    /// The payload passed its checksum but does not decode (a writer bug or a hand-made file).
    Malformed,
    /// The file's layer shapes are not those of the policy type it is being read into.
    ShapeMismatch {
        /// The shapes recorded in the file.
        found: Shape,
        /// The shapes the reader was built for.
        expected: Shape,
    },
    /// The file holds weights of another number format (f32 where int8 is expected, or back).
    WrongNumberFormat {
        /// The number format recorded in the file.
        found: NumberFormat,
        /// The number format the reader expected.
        expected: NumberFormat,
    },
    /// The output buffer is too small for the encoded model.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
    /// A weight or scale is NaN or infinite, or cannot be represented in the quantised format.
    BadWeights,
    /// An observation layout this crate cannot build (a lead history of 0 or more than
    /// [`MAX_HISTORY`](crate::observation::MAX_HISTORY) readings, an unknown name), or a model
    /// file whose input width is not its layout's.
    BadLayout,
}

/// What is wrong with one line of a profile CSV.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CsvErrorKind {
    /// The first line is not the header `speed`.
    MissingHeader,
    /// The value does not parse as a number.
    NotANumber,
    /// The value is NaN or infinite.
    NonFinite,
    /// The value is a negative speed.
    Negative,
    /// The file has fewer samples than one chunk (docs/SEMANTICS.md §3); `line` is the last line read.
    TooShort {
        /// Samples found.
        found: usize,
        /// Samples needed.
        needed: usize,
    },
    /// The file has more samples than the caller's buffer holds.
    TooLong {
        /// The buffer's capacity.
        capacity: usize,
    },
    /// A scene CSV's first line is neither `speed` nor the scene header
    /// ([`scene::CSV_HEADER`](crate::scene::CSV_HEADER)).
    MissingSceneHeader,
    /// A line of a scene CSV has another number of fields than its header.
    FieldCount {
        /// Fields on the line.
        found: usize,
        /// Fields of the header.
        expected: usize,
    },
    /// A scene's cut is neither a finite gap `> 0` (m) nor `+` and a finite distance `≥ 0` (m).
    BadCut,
    /// A scene's reading error is not a finite number, or only one of the two is given.
    BadReadingError,
    /// A scene gives reading errors on some steps but not on all.
    ReadingErrorsOnSomeSteps,
    /// A scene CSV has no samples.
    NoSamples,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFiniteAction => f.write_str("the action is NaN or infinite"),
            Error::EpisodeOver => f.write_str("the episode is over: reset before stepping again"),
            Error::EmptyProfile => f.write_str("the lead profile has no samples"),
            Error::Csv { line, kind } => write!(f, "line {line}: {kind}"),
            Error::Truncated => f.write_str("model file is truncated"),
            Error::BadMagic => f.write_str("not a model file (the magic bytes are not `ACCP`)"),
            Error::UnsupportedVersion(v) => write!(
                f,
                "model file format version {v} is not supported (this reader knows versions {} to {})",
                crate::model::PAPER_VERSION,
                crate::model::FORMAT_VERSION
            ),
            Error::BadCrc { stored, computed } => {
                write!(f, "model file is corrupt: CRC-32 stored {stored:#010x}, computed {computed:#010x}")
            }
            Error::TrailingBytes(n) => {
                write!(f, "model file has {n} trailing bytes after its checksum")
            }
            Error::Malformed => f.write_str("model file payload is malformed"),
            Error::ShapeMismatch { found, expected } => {
                write!(f, "model shapes {found} do not match the policy this reader was built for, {expected}")
            }
            Error::WrongNumberFormat { found, expected } => {
                write!(f, "model file holds {found} weights, expected {expected}")
            }
            Error::BufferTooSmall { needed } => {
                write!(f, "output buffer too small: {needed} bytes needed")
            }
            Error::BadWeights => f.write_str("a weight or scale is non-finite or not representable"),
            Error::BadLayout => f.write_str(
                "bad observation layout (expected paper, prev, leadK or leadK+prev with K in 1..=8, \
                 and a model input as wide as its layout)",
            ),
        }
    }
}

impl fmt::Display for CsvErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CsvErrorKind::MissingHeader => f.write_str("expected the header `speed`"),
            CsvErrorKind::NotANumber => f.write_str("not a number"),
            CsvErrorKind::NonFinite => f.write_str("speed is NaN or infinite"),
            CsvErrorKind::Negative => f.write_str("speed is negative"),
            CsvErrorKind::TooShort { found, needed } => {
                write!(f, "only {found} samples, at least {needed} needed (one chunk)")
            }
            CsvErrorKind::TooLong { capacity } => write!(f, "more than {capacity} samples"),
            CsvErrorKind::MissingSceneHeader => {
                write!(f, "expected the header `speed` or `{}`", crate::scene::CSV_HEADER)
            }
            CsvErrorKind::FieldCount { found, expected } => write!(f, "{found} fields, the header has {expected}"),
            CsvErrorKind::BadCut => {
                f.write_str("a cut is a gap > 0 (m, a vehicle cutting in) or + and a distance >= 0 (m, beyond the gap)")
            }
            CsvErrorKind::BadReadingError => {
                f.write_str("reading errors are two finite numbers (lead speed m/s, gap m) or both empty")
            }
            CsvErrorKind::ReadingErrorsOnSomeSteps => {
                f.write_str("reading errors on some steps only: give them on every step or on none")
            }
            CsvErrorKind::NoSamples => f.write_str("no samples"),
        }
    }
}

impl core::error::Error for Error {}
