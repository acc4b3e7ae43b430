//! The actor shapes this project builds, listed once.
//!
//! An [`Mlp`](crate::policy::Mlp) has its widths in its type, as firmware wants; a host program
//! that reads a model file learns the widths at run time and dispatches over this list. Every
//! list of shapes in the workspace is made from [`for_supported_shapes!`](crate::for_supported_shapes):
//! the host's float and quantised policy enums, the firmware image's and the C library's build
//! scripts, and the trainer's check of `--actor-hidden`.

/// Calls `$m! { H256 => (256, 256), … }` with the hidden widths `(H1, H2)` of every supported
/// actor `OBS_DIM → H1 → H2 → ACT_DIM`, each with a variant name.
///
/// ```
/// macro_rules! widths {
///     ($($variant:ident => ($h1:literal, $h2:literal)),* $(,)?) => { [$($h1),*] };
/// }
/// assert_eq!(acc_core::for_supported_shapes!(widths), [256, 128, 64, 32, 16, 8]);
/// ```
#[macro_export]
macro_rules! for_supported_shapes {
    ($m:ident) => {
        $m! {
            H256 => (256, 256),
            H128 => (128, 128),
            H64 => (64, 64),
            H32 => (32, 32),
            H16 => (16, 16),
            H8 => (8, 8),
        }
    };
}

macro_rules! pairs {
    ($($variant:ident => ($h1:literal, $h2:literal)),* $(,)?) => { &[$(($h1, $h2)),*] };
}

/// The hidden widths `(H1, H2)` of every supported actor, widest first.
pub const SUPPORTED: &[(usize, usize)] = for_supported_shapes!(pairs);

/// Whether an actor of hidden widths `h1`, `h2` is supported.
pub fn is_supported(h1: usize, h2: usize) -> bool {
    SUPPORTED.contains(&(h1, h2))
}

/// Writes the supported shapes as `3→256→256→1, 3→128→128→1, …` (for error messages).
#[derive(Debug, Clone, Copy)]
pub struct SupportedList;

impl core::fmt::Display for SupportedList {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        for (i, (h1, h2)) in SUPPORTED.iter().enumerate() {
            let sep = if i == 0 { "" } else { ", " };
            write!(f, "{sep}{}→{h1}→{h2}→{}", crate::OBS_DIM, crate::ACT_DIM)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_list_and_its_text() {
        assert!(is_supported(64, 64) && is_supported(8, 8) && !is_supported(100, 100) && !is_supported(64, 32));
        assert_eq!(SupportedList.to_string(), "3→256→256→1, 3→128→128→1, 3→64→64→1, 3→32→32→1, 3→16→16→1, 3→8→8→1");
    }
}
