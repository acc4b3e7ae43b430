//! The actor shapes this project builds, listed once.
//!
//! An [`Mlp`](crate::policy::Mlp) has its widths in its type, as firmware wants; a host program
//! that reads a model file learns the widths at run time and dispatches over this list. Every
//! list of shapes in the workspace is made from [`for_supported_shapes!`](crate::for_supported_shapes):
//! the host's float and quantised policy enums, the firmware image's and the C library's build
//! scripts, and the trainer's check of `--actor-hidden`.

/// Calls `$m! { H256 => (3, 256, 256), … }` with the input width and the hidden widths
/// `(IN, H1, H2)` of every supported actor `IN → H1 → H2 → ACT_DIM`, each with a variant name.
///
/// The paper's three inputs come at every hidden width; the richer layouts'
/// ([`crate::observation`]: 4 to 11 inputs) at 256 × 256 (the paper's size), 64 × 64 (the
/// microcontroller size) and 16 × 16 (the test fixtures' size).
///
/// ```
/// macro_rules! widths {
///     ($($variant:ident => ($i:literal, $h1:literal, $h2:literal)),* $(,)?) => { [$(($i, $h1)),*] };
/// }
/// let all = acc_core::for_supported_shapes!(widths);
/// assert_eq!(all[..6], [(3, 256), (3, 128), (3, 64), (3, 32), (3, 16), (3, 8)]);
/// assert_eq!(all.len(), 6 + 8 * 3);
/// ```
#[macro_export]
macro_rules! for_supported_shapes {
    ($m:ident) => {
        $m! {
            H256 => (3, 256, 256),
            H128 => (3, 128, 128),
            H64 => (3, 64, 64),
            H32 => (3, 32, 32),
            H16 => (3, 16, 16),
            H8 => (3, 8, 8),
            I4H256 => (4, 256, 256), I4H64 => (4, 64, 64), I4H16 => (4, 16, 16),
            I5H256 => (5, 256, 256), I5H64 => (5, 64, 64), I5H16 => (5, 16, 16),
            I6H256 => (6, 256, 256), I6H64 => (6, 64, 64), I6H16 => (6, 16, 16),
            I7H256 => (7, 256, 256), I7H64 => (7, 64, 64), I7H16 => (7, 16, 16),
            I8H256 => (8, 256, 256), I8H64 => (8, 64, 64), I8H16 => (8, 16, 16),
            I9H256 => (9, 256, 256), I9H64 => (9, 64, 64), I9H16 => (9, 16, 16),
            I10H256 => (10, 256, 256), I10H64 => (10, 64, 64), I10H16 => (10, 16, 16),
            I11H256 => (11, 256, 256), I11H64 => (11, 64, 64), I11H16 => (11, 16, 16),
        }
    };
}

macro_rules! triples {
    ($($variant:ident => ($i:literal, $h1:literal, $h2:literal)),* $(,)?) => { &[$(($i, $h1, $h2)),*] };
}

/// The widths `(IN, H1, H2)` of every supported actor: the paper's inputs widest first, then the
/// richer layouts'.
pub const SUPPORTED: &[(usize, usize, usize)] = for_supported_shapes!(triples);

/// Whether an actor of `input` inputs and hidden widths `h1`, `h2` is supported.
pub fn is_supported(input: usize, h1: usize, h2: usize) -> bool {
    SUPPORTED.contains(&(input, h1, h2))
}

/// Writes the supported shapes grouped by hidden widths, as
/// `3→256→256→1 … 11→256→256→1, 3→128→128→1, …` (for error messages).
#[derive(Debug, Clone, Copy)]
pub struct SupportedList;

impl core::fmt::Display for SupportedList {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut first = true;
        for (k, &(_, h1, h2)) in SUPPORTED.iter().enumerate() {
            if SUPPORTED[..k].iter().any(|&(_, a, b)| (a, b) == (h1, h2)) {
                continue;
            }
            let mut inputs = SUPPORTED.iter().filter(|&&(_, a, b)| (a, b) == (h1, h2)).map(|t| t.0);
            let lo = inputs.next().unwrap_or(0);
            let hi = inputs.next_back().unwrap_or(lo);
            let sep = if first { "" } else { ", " };
            first = false;
            let out = crate::ACT_DIM;
            if hi == lo {
                write!(f, "{sep}{lo}→{h1}→{h2}→{out}")?;
            } else {
                write!(f, "{sep}{lo}…{hi}→{h1}→{h2}→{out}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_and_its_text() {
        assert!(is_supported(3, 64, 64) && is_supported(3, 8, 8) && !is_supported(3, 100, 100));
        assert!(
            !is_supported(3, 64, 32) && is_supported(11, 64, 64) && !is_supported(7, 8, 8) && !is_supported(12, 64, 64)
        );
        assert_eq!(
            SupportedList.to_string(),
            "3…11→256→256→1, 3→128→128→1, 3…11→64→64→1, 3→32→32→1, 3…11→16→16→1, 3→8→8→1"
        );
        // Every layout has an actor at the paper's, the microcontroller's and the fixtures' size.
        for k in 1..=crate::observation::MAX_HISTORY {
            for (filters, prev) in [(false, false), (false, true), (true, false), (true, true)] {
                if let Ok(l) = crate::observation::Layout::new(k, filters, prev) {
                    let w = l.width();
                    assert!([256, 64, 16].iter().all(|&h| is_supported(w, h, h)), "{w}");
                }
            }
        }
    }
}
