//! Controllers (filled by later issues).
