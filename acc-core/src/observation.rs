//! What the policy sees: the observation layout, and the window of past readings it needs
//! (docs/SEMANTICS.md §4a).
//!
//! The plant's reading after each step is `[v, v_lead, d]`
//! ([`Observation`](crate::dynamics::Observation)). A [`Layout`]
//! says which inputs the policy is given, always in this order:
//!
//! ```text
//! [v, v_lead(t), d, v_lead(t-1), …, v_lead(t-K+1), f½, f¼, f⅛, a_prev]
//!  └── the reading ┘ └── K − 1 older lead readings ──┘ └ filters ┘  └ if `previous_command`
//! ```
//!
//! `K = 1` without filters or the previous command is the paper's `[v, v_lead, d]`,
//! [`Layout::PAPER`]: the paper's inputs are a prefix of every layout. The filters are the
//! [lead-speed filter bank](crate::lead_filters) (memories of about 2, 4 and 8 steps), the inputs
//! [`PredictedCth`](crate::classical::PredictedCth) predicts the lead's coming speed from. The
//! previous command is the acceleration applied in the step just taken (m/s² on the float path,
//! mm/s² on the integer path): the reward charges `0.1·|a − a_prev|`, and without it the policy
//! cannot see the jerk it pays for.
//!
//! A [`Window`] keeps what a layout needs between steps in fixed-size storage (a ring of the last
//! [`MAX_HISTORY`] lead readings and the filters), generic over the number type: `f32` in SI units
//! on the host, `i32` in mm/s and mm in the firmware. The input it builds is a [`heapless::Vec`].
//! The ring is not heapless's `HistoryBuf`: its `write` indexes the storage by a field the
//! optimiser cannot bound, which links a panic path into the control step, and the firmware's
//! panic-never proof (RELIABILITY.md) refuses that; an index taken modulo the (power-of-two)
//! capacity has none. The first reading of an episode fills the history (its lead speed `K`
//! times) and starts the filters; before the first step the previous command is zero, as the
//! plant's own `a_prev` is.
//!
//! ```
//! use acc_core::observation::{Layout, Window};
//!
//! let layout = Layout::new(3, false, true).unwrap();
//! let mut w = Window::<f32>::new(layout);
//! w.push([10.0, 10.0, 17.5], 0.0);
//! assert_eq!(w.input().as_slice(), [10.0, 10.0, 17.5, 10.0, 10.0, 0.0]);
//! w.push([10.5, 11.0, 18.0], 0.5);
//! w.push([11.0, 12.0, 19.0], 0.5);
//! assert_eq!(w.input().as_slice(), [11.0, 12.0, 19.0, 11.0, 10.0, 0.5]);
//! assert_eq!(layout.to_string(), "lead3+prev");
//!
//! let filters = Layout::from_name("filters+prev").unwrap();
//! let mut w = Window::<f32>::new(filters);
//! w.push([10.0, 8.0, 17.5], 0.0);
//! w.push([10.0, 16.0, 17.5], 1.0);
//! assert_eq!(w.input().as_slice(), [10.0, 16.0, 17.5, 12.0, 10.0, 9.0, 1.0]);
//! ```

use core::fmt;

use serde::{Deserialize, Serialize};

use crate::{
    Error, OBS_DIM,
    lead_filters::{FILTERS, LeadFilters, Smooth},
};

/// The longest lead-speed history a layout may ask for (a power of two: the ring's index is taken
/// modulo it).
pub const MAX_HISTORY: usize = 8;
const _: () = assert!(MAX_HISTORY.is_power_of_two());
/// The widest input a layout may give: the reading, `MAX_HISTORY − 1` older lead speeds and the
/// previous command (with the filters, the history is shorter: [`Layout::new`] keeps every
/// layout within this width).
pub const MAX_INPUT: usize = OBS_DIM + MAX_HISTORY - 1 + 1;

/// Which inputs the policy is given (see the [module docs](self)). Recorded in the model file
/// (docs/SEMANTICS.md §8: version 2 without the filters field, version 3 with it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Layout {
    lead_history: u8,
    previous_command: bool,
    /// Absent from the JSON interop files written before the filters existed.
    #[serde(default)]
    filters: bool,
}

impl Default for Layout {
    fn default() -> Self {
        Layout::PAPER
    }
}

impl Layout {
    /// The paper's `[v, v_lead, d]`.
    pub const PAPER: Layout = Layout { lead_history: 1, previous_command: false, filters: false };

    /// The last `lead_history` lead readings (the newest in the reading), the lead-speed filters
    /// when `filters`, and the previous command when `previous_command`.
    ///
    /// # Errors
    ///
    /// [`Error::BadLayout`] when `lead_history` is 0 or above [`MAX_HISTORY`], or the inputs
    /// would be more than [`MAX_INPUT`].
    pub const fn new(lead_history: usize, filters: bool, previous_command: bool) -> Result<Layout, Error> {
        if lead_history == 0 || lead_history > MAX_HISTORY {
            return Err(Error::BadLayout);
        }
        let layout = Layout { lead_history: lead_history as u8, previous_command, filters };
        if layout.width() > MAX_INPUT {
            return Err(Error::BadLayout);
        }
        Ok(layout)
    }

    /// [`Layout::new`] for a constant initialiser (generated source bakes a policy's layout so).
    ///
    /// # Panics
    ///
    /// When [`Layout::new`] refuses the arguments; in a `static` or `const` initialiser that is a
    /// compile error, never a run-time panic.
    pub const fn expect_valid(lead_history: usize, filters: bool, previous_command: bool) -> Layout {
        match Layout::new(lead_history, filters, previous_command) {
            Ok(l) => l,
            Err(_) => panic!("not a valid observation layout"),
        }
    }

    /// Lead readings the policy sees (`K`, at least 1).
    pub const fn lead_history(self) -> usize {
        self.lead_history as usize
    }

    /// Whether the policy sees the lead-speed filters.
    pub const fn filters(self) -> bool {
        self.filters
    }

    /// Whether the policy sees the previous command.
    pub const fn previous_command(self) -> bool {
        self.previous_command
    }

    /// The input width: `3 + (K − 1) + 3·[filters] + [previous command]`.
    pub const fn width(self) -> usize {
        OBS_DIM + self.lead_history as usize - 1
            + if self.filters { FILTERS } else { 0 }
            + self.previous_command as usize
    }

    /// Whether this is [`Layout::PAPER`].
    pub const fn is_paper(self) -> bool {
        self.lead_history == 1 && !self.previous_command && !self.filters
    }

    /// Whether a decoded layout is one this crate can build (a file's bytes may say anything).
    pub const fn is_valid(self) -> bool {
        Layout::new(self.lead_history as usize, self.filters, self.previous_command).is_ok()
    }

    /// Parses the name [`Layout`]'s `Display` writes: `paper`, or `+`-joined in this order
    /// `leadK` (K > 1), `filters`, `prev`, such as `lead4+prev` or `filters+prev` (`lead1` is
    /// accepted for `paper`, and `lead1+…` for the same without it).
    ///
    /// # Errors
    ///
    /// [`Error::BadLayout`] for any other text, or a layout [`Layout::new`] refuses.
    pub fn from_name(name: &str) -> Result<Layout, Error> {
        if name == "paper" {
            return Ok(Layout::PAPER);
        }
        let mut parts = name.split('+').peekable();
        let mut k = 1;
        if let Some(lead) = parts.peek().and_then(|p| p.strip_prefix("lead")) {
            k = lead.parse::<usize>().map_err(|_| Error::BadLayout)?;
            parts.next();
        }
        let filters = parts.next_if_eq(&"filters").is_some();
        let prev = parts.next_if_eq(&"prev").is_some();
        if parts.next().is_some() || name.is_empty() {
            return Err(Error::BadLayout);
        }
        Layout::new(k, filters, prev)
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_paper() {
            return f.write_str("paper");
        }
        let mut sep = "";
        if self.lead_history > 1 {
            write!(f, "lead{}", self.lead_history)?;
            sep = "+";
        }
        if self.filters {
            write!(f, "{sep}filters")?;
            sep = "+";
        }
        if self.previous_command {
            write!(f, "{sep}prev")?;
        }
        Ok(())
    }
}

/// The inputs a policy is given at one step: the first [`Layout::width`] values.
pub type Input<T> = heapless::Vec<T, MAX_INPUT>;

/// What a [`Layout`] needs between steps: the newest reading, the last lead speeds, the
/// lead-speed filters and the previous command, in fixed-size storage. It starts empty; the first
/// reading fills the lead history and starts the filters.
#[derive(Debug, Clone)]
pub struct Window<T: Copy> {
    layout: Layout,
    started: bool,
    reading: [T; OBS_DIM],
    /// The last lead readings: the newest at `lead[newest]`, older ones before it (cyclically).
    lead: [T; MAX_HISTORY],
    newest: usize,
    filters: LeadFilters<T>,
    previous: T,
}

impl<T: Copy + Default + Smooth> Window<T> {
    /// An empty window (before the episode's first reading).
    pub fn new(layout: Layout) -> Self {
        let zero = T::default();
        Window {
            layout,
            started: false,
            reading: [zero; OBS_DIM],
            lead: [zero; MAX_HISTORY],
            newest: 0,
            filters: LeadFilters::start(zero),
            previous: zero,
        }
    }

    /// Records a reading and the command applied in the step before it (zero before the first
    /// step, as the plant's own `a_prev` is). The first reading fills the lead history and
    /// starts the filters.
    pub fn push(&mut self, reading: [T; OBS_DIM], previous_command: T) {
        let v_lead = reading[1];
        if self.started {
            self.newest = (self.newest + 1) % MAX_HISTORY;
            self.lead[self.newest] = v_lead;
            self.filters.update(v_lead);
        } else {
            self.lead = [v_lead; MAX_HISTORY];
            self.filters = LeadFilters::start(v_lead);
            self.started = true;
        }
        self.reading = reading;
        self.previous = previous_command;
    }

    /// [`Window::push`], then [`Window::input_array`]: the input for this step.
    pub fn next<const IN: usize>(&mut self, reading: [T; OBS_DIM], previous_command: T) -> [T; IN] {
        self.push(reading, previous_command);
        self.input_array()
    }

    /// The layout this window builds.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The newest reading.
    pub fn reading(&self) -> [T; OBS_DIM] {
        self.reading
    }

    /// The policy's input in the layout's order (see the [module docs](self)).
    pub fn input(&self) -> Input<T> {
        let mut x = Input::new();
        // The width is at most MAX_INPUT, so no push can fail.
        self.each(self.layout, |v| {
            let _ = x.push(v);
        });
        x
    }

    /// The input as the fixed-size array a policy of input width `IN` takes. `IN` is the
    /// layout's [`width`](Layout::width) for every decoded policy (decoding checks the pairing);
    /// for any other `IN` (a programmer error, caught by a debug assertion) the input is cut or
    /// padded with zeros: the control path never panics.
    pub fn input_array<const IN: usize>(&self) -> [T; IN] {
        self.input_array_in(self.layout)
    }

    /// [`Window::input_array`] in the layout `layout` instead of the window's own (the window
    /// keeps what every layout reads): for a caller that knows the layout at compile time, as the
    /// firmware knows its baked policy's, so that the other layouts' branches fold away.
    pub fn input_array_in<const IN: usize>(&self, layout: Layout) -> [T; IN] {
        debug_assert_eq!(layout.width(), IN, "a {IN}-input policy fed the layout {}", layout);
        let mut x = [T::default(); IN];
        let mut slots = x.iter_mut();
        self.each(layout, |v| {
            if let Some(slot) = slots.next() {
                *slot = v;
            }
        });
        x
    }

    /// Hands `f` the layout's inputs in order: the reading's three values, the older lead speeds
    /// newest first, the filters, the previous command.
    fn each(&self, layout: Layout, mut f: impl FnMut(T)) {
        self.reading.into_iter().for_each(&mut f);
        for back in 1..layout.lead_history() {
            f(self.lead[(self.newest + MAX_HISTORY - back) % MAX_HISTORY]);
        }
        if layout.filters() {
            self.filters.values().into_iter().for_each(&mut f);
        }
        if layout.previous_command() {
            f(self.previous);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_reports_its_layout_and_its_newest_reading() {
        let layout = Layout::new(4, false, true).unwrap();
        let mut w = Window::<i32>::new(layout);
        assert_eq!(w.layout(), layout);
        w.push([10_000, 9_500, 17_500], 0);
        w.push([10_200, 9_800, 17_100], 200);
        assert_eq!(w.reading(), [10_200, 9_800, 17_100]);
        assert_eq!(w.input().as_slice(), [10_200, 9_800, 17_100, 9_500, 9_500, 9_500, 200]);
    }

    #[test]
    fn names_round_trip_and_widths() {
        let mut layouts = 0;
        for k in 1..=MAX_HISTORY {
            for filters in [false, true] {
                for prev in [false, true] {
                    let Ok(l) = Layout::new(k, filters, prev) else {
                        // Only the filters with the longest histories are too wide.
                        assert!(filters && 2 + k + 3 + prev as usize > MAX_INPUT, "{k} {prev}");
                        continue;
                    };
                    layouts += 1;
                    assert_eq!(Layout::from_name(&l.to_string()), Ok(l));
                    assert_eq!(l.width(), 2 + k + 3 * filters as usize + prev as usize);
                    assert!(l.width() <= MAX_INPUT && l.is_valid());
                }
            }
        }
        assert_eq!(layouts, 16 + 6 + 5);
        // A decoded layout may hold anything: the ones `new` refuses are not valid.
        for (k, filters, prev) in [(0, false, false), (MAX_HISTORY + 1, false, true), (MAX_HISTORY, true, true)] {
            let l = Layout { lead_history: k as u8, filters, previous_command: prev };
            assert_eq!(l.is_valid(), Layout::new(k, filters, prev).is_ok(), "{k} {filters} {prev}");
            assert!(!l.is_valid(), "{k} {filters} {prev}");
        }
        assert_eq!(Layout::from_name("filters+prev").unwrap().width(), 7);
        assert_eq!(Layout::from_name("lead4+filters").unwrap().to_string(), "lead4+filters");
        assert_eq!(Layout::from_name("lead1+filters"), Layout::from_name("filters"));
        assert_eq!(Layout::from_name("paper"), Ok(Layout::PAPER));
        assert_eq!(Layout::from_name("lead1"), Ok(Layout::PAPER));
        assert_eq!(Layout::from_name("prev").unwrap().width(), 4);
        for bad in [
            "",
            "lead0",
            "lead9",
            "lead",
            "paper+prev",
            "lead4+prev+prev",
            "Lead4",
            "lead-1",
            "prev+filters",
            "filters+lead4",
            "lead8+filters",
            "lead2+",
            "+prev",
        ] {
            assert_eq!(Layout::from_name(bad), Err(Error::BadLayout), "{bad}");
        }
        assert_eq!(Layout::new(0, false, true), Err(Error::BadLayout));
        assert!(Layout::PAPER.is_paper() && !Layout::new(1, false, true).unwrap().is_paper());
    }

    #[test]
    fn the_paper_layout_is_the_reading() {
        let mut w = Window::new(Layout::PAPER);
        assert_eq!(w.next::<3>([1, 2, 3], 0), [1, 2, 3]);
        assert_eq!(w.next::<3>([4, 5, 6], 7), [4, 5, 6]);
    }

    #[test]
    fn the_history_is_newest_first_and_fills_at_reset() {
        let l = Layout::new(MAX_HISTORY, false, true).unwrap();
        let mut w = Window::new(l);
        w.push([0, 100, 0], 0);
        assert_eq!(w.input().as_slice(), [0, 100, 0, 100, 100, 100, 100, 100, 100, 100, 0]);
        for k in 1..=10 {
            w.push([k, 100 + k, 2 * k], -k);
        }
        // Newest lead reading 110 in the reading, then 109 … 103, then the last command.
        assert_eq!(w.input().as_slice(), [10, 110, 20, 109, 108, 107, 106, 105, 104, 103, -10]);
        let short = Window { layout: Layout::new(2, false, false).unwrap(), ..w.clone() };
        assert_eq!(short.input().as_slice(), [10, 110, 20, 109]);
    }

    #[test]
    fn the_filters_come_after_the_history_and_before_the_command() {
        let mut w = Window::new(Layout::new(2, true, true).unwrap());
        w.push([0, 8_000, 0], 0);
        assert_eq!(w.input().as_slice(), [0, 8_000, 0, 8_000, 8_000, 8_000, 8_000, 0]);
        w.push([1, 16_000, 2], -3);
        assert_eq!(w.input().as_slice(), [1, 16_000, 2, 8_000, 12_000, 10_000, 9_000, -3]);
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "a 3-input policy fed the layout prev")]
    fn a_policy_of_another_width_is_a_programmer_error() {
        let mut w = Window::new(Layout::new(1, false, true).unwrap());
        let _ = w.next::<3>([0.0f32; 3], 0.0);
    }
}
