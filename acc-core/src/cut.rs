//! A change of the vehicle ahead between two steps (docs/SEMANTICS.md §13): a vehicle cutting in
//! at a shorter gap, or the lead leaving and revealing another further ahead.

/// A change of the vehicle ahead, before the command of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cut {
    /// The 0-based step before whose command the change happens.
    pub step: usize,
    /// The new gap.
    pub gap: CutGap,
}

/// Where the new vehicle ahead is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CutGap {
    /// At this gap (m): a vehicle cutting in.
    At(f32),
    /// This much further than the vehicle that left (m): a cut-out revealing another.
    Beyond(f32),
}

impl CutGap {
    /// The gap after the change, from the gap `d` before it (m).
    pub fn resolve(self, d: f32) -> f32 {
        match self {
            CutGap::At(g) => g,
            CutGap::Beyond(extra) => d + extra,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cut_in_sets_the_gap_and_a_cut_out_adds_to_it() {
        assert_eq!(CutGap::At(5.0).resolve(30.0), 5.0);
        assert_eq!(CutGap::Beyond(60.0).resolve(30.0), 90.0);
    }
}
