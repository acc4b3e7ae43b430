//! The sensor guard: it validates each frame of readings against the plant's kinematics,
//! rebuilds a lost or implausible channel from the other two, and decides when the policy may
//! not be trusted with the result.
//!
//! In this plant any one channel follows from the other two and the last command (analytical
//! redundancy): `v ← max(0, v + a·dt)`, `d ← d + (v_lead − v)·dt`. The guard keeps one
//! channel state per reading, named by [`EGO`], [`LEAD`] and [`GAP`].

use crate::dynamics::Observation;

/// Sensor readings as an ECU receives them: integers in mm/s and mm, each with a validity flag
/// (a CAN signal's qualifier; the host sets it false for a NaN or infinite reading).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorFrame {
    /// Ego speed (mm/s).
    pub v: i32,
    /// Lead speed (mm/s).
    pub v_lead: i32,
    /// Gap (mm).
    pub d: i32,
    /// Validity of `v`, `v_lead`, `d`.
    pub valid: [bool; 3],
}

/// Speed readings are saturated to `[0, SPEED_MAX_MM]` mm/s (252 km/h).
pub const SPEED_MAX_MM: i32 = 70_000;
/// Gap readings are saturated to `[0, GAP_MAX_MM]` mm (a long-range radar's reach).
pub const GAP_MAX_MM: i32 = 250_000;
/// A channel without an accepted reading is estimated (see [`Guard::check`]) for at most
/// this many steps; after that the controller answers with a fallback.
pub const RECKON_STEPS: u8 = 20;
/// The fallback (mm/s²) when a speed has been unknown for more than [`RECKON_STEPS`] steps (or
/// before every channel has had a reading): a moderate, comfortable brake. When only the gap is
/// unknown that long, the fallback instead matches the lead's speed without ever accelerating:
/// `a = min(0, (v_lead − v) / 2 s)`.
pub const SAFE_ACTION_MM: i32 = -1_500;
/// Largest plausible distance (mm/s) of an ego-speed reading from `v_prev + a_prev·dt`: the plant
/// integrates exactly the commanded acceleration, so this only covers sensor rounding and noise.
pub const MAX_EGO_SPEED_SURPRISE_MM: i32 = 1_000;
/// Largest plausible change of the lead speed in one step (mm/s). Above it the lead-speed reading
/// is blamed; below it, an inconsistency between gap and speeds is blamed on the gap.
pub const MAX_LEAD_SPEED_STEP_MM: i32 = 8_000;
/// Most negative speed reading (mm/s) taken as sensor noise around standstill and saturated to 0;
/// below it the reading is implausible (no speed in this plant is negative).
pub const MAX_NEGATIVE_SPEED_MM: i32 = 500;
/// A reading equal to the unit to its predecessor is a stuck sensor when its estimate moved by
/// more than this (mm/s or mm): the readings' own rounding, with room to spare.
pub const STUCK_MARGIN: i32 = 50;
/// A lead-speed reading repeated exactly is a stuck sensor when the gap, over the frames it has
/// been repeated, has moved this much (mm) more than the repeated speed explains.
pub const STUCK_DRIFT_MM: i32 = 500;
/// Largest plausible distance (mm) of a gap reading from `d_prev + (v_lead − v)·dt`.
pub const MAX_GAP_SURPRISE_MM: i32 = 2_000;

/// What the guard did with one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GuardReport {
    /// Channels that were invalid and held at their last value.
    pub held: u8,
    /// Channels that were saturated into range.
    pub saturated: u8,
    /// Channels whose valid-flagged reading was implausible (a jump no vehicle makes) and was
    /// treated as invalid.
    pub implausible: u8,
    /// Whether the safe action replaced the policy's.
    pub safe_action: bool,
    /// Whether the safety envelope lowered the command (set by the controller, after the guard).
    pub envelope: bool,
}

/// Running counts of sensor faults, for reports. Each saturates at `u32::MAX` (never wraps: at
/// 100 steps a second that is 497 days of faults on every step); 32-bit, so that the controller's
/// state needs no 64-bit arithmetic or alignment on a 32-bit core.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultCounts {
    /// Channel readings held at their last valid value.
    pub held: u32,
    /// Channel readings saturated into range.
    pub saturated: u32,
    /// Channel readings rejected as implausible.
    pub implausible: u32,
    /// Steps answered with the safe action.
    pub safe_actions: u32,
    /// Steps whose command the safety envelope lowered (not a sensor fault: counted here so that
    /// one report holds what the controller overrode).
    pub envelope_steps: u32,
}

/// Index of the ego-speed channel in [`SensorFrame::valid`] and in the guard's arrays.
pub const EGO: usize = 0;
/// Index of the lead-speed channel.
pub const LEAD: usize = 1;
/// Index of the gap channel.
pub const GAP: usize = 2;

/// What the guard keeps of one channel between frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Channel {
    /// The value the controller uses: the accepted reading or the estimate (sensor units).
    value: i32,
    /// Steps since the value last came from a reading or an exact estimate.
    stale: u8,
    /// Whether the channel has had a value at all.
    seen: bool,
    /// The previous reading, saturated (0 when it was flagged invalid).
    previous: i32,
    /// Whether the previous reading was flagged valid.
    previous_valid: bool,
    /// Frames in a row whose reading was not accepted.
    rejected: u8,
    /// While the reading repeats exactly and is accepted: the summed distance of the reading
    /// from its estimate over those frames (how far the channel should have moved); 0 otherwise.
    drift: i32,
}

impl Channel {
    /// A reading repeated to the unit while the channel's estimate moved on is a stuck sensor,
    /// however close it still is.
    fn frozen(&self, reading: i32) -> bool {
        self.previous_valid && reading == self.previous
    }

    /// The channel's drift after this reading: the summed distance from the estimate over the
    /// frames the reading has repeated, 0 when it did not repeat.
    fn drift_after(&self, reading: i32, against_estimate: i32) -> i32 {
        if self.frozen(reading) { self.drift.saturating_add(against_estimate) } else { 0 }
    }

    /// Whether an accepted reading is implausible: it fails against its estimate (or is stuck:
    /// repeated while the estimate moved on by more than [`STUCK_MARGIN`] in all, `drift`),
    /// unless it is re-acquired against its own previous reading.
    fn implausible(&self, reading: i32, against_estimate: i32, against_previous: i32, limit: i32, drift: i32) -> bool {
        let fine = |err: i32| err.saturating_abs() <= limit;
        let stuck = self.frozen(reading) && drift.saturating_abs() > STUCK_MARGIN;
        // Only an aged estimate may have drifted: an exact one is never overruled.
        let reacquired =
            self.stale > 0 && self.rejected >= RECKON_STEPS && self.previous_valid && fine(against_previous) && !stuck;
        self.seen && (!fine(against_estimate) || stuck) && !reacquired
    }

    /// Whether the value is exact: a reading, or estimates from readings only since one.
    fn exact(&self) -> bool {
        self.seen && self.stale == 0
    }

    /// Whether the value is recent enough to act on.
    fn fresh(&self) -> bool {
        self.seen && self.stale <= RECKON_STEPS
    }
}

/// One frame's readings after saturation, and which of them are accepted so far.
#[derive(Debug, Clone, Copy)]
struct Readings {
    /// Saturated readings (0 where the channel was flagged invalid).
    x: [i32; 3],
    /// Accepted readings.
    ok: [bool; 3],
    /// Each channel's drift after this frame (see `Channel::drift`).
    drift: [i32; 3],
    /// The stuck-lead rule's drift after this frame (see `Guard::lead_gap_drift`).
    lead_gap_drift: i32,
}

/// What the guard tells the controller to do with a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Every channel is fresh: run the policy on these values `[v, v_lead, d]` (sensor units).
    Trust([i32; 3]),
    /// Some channel is too old to act on: command this acceleration (mm/s²) instead.
    Fallback(i32),
}

/// The sensor guard's state.
#[derive(Debug, Clone, Default)]
pub struct Guard {
    channels: [Channel; 3],
    /// The last command (mm/s²), which the ego-speed prediction integrates.
    a_prev: i32,
    /// While the lead reading repeats exactly and the gap is read: the summed distance of the gap
    /// readings from what the repeated lead speed predicts (mm).
    lead_gap_drift: i32,
    /// Fault counts since start.
    pub faults: FaultCounts,
}

impl Guard {
    /// A guard that has seen nothing yet.
    pub fn new() -> Self {
        Guard::default()
    }

    /// The values the guard holds now, `[v, v_lead, d]` in sensor units (readings or estimates).
    pub fn values(&self) -> [i32; 3] {
        self.channels.map(|c| c.value)
    }

    /// The values the safety envelope bounds the command on: [`Guard::values`], but for the lead
    /// speed and the gap the lower of the value and the last frame's reading when that was flagged
    /// valid (saturated into range, so a negative reading counts as 0).
    ///
    /// The guard rejects a reading that breaks the plant's kinematics, and a real cut-in does (a
    /// vehicle enters at a shorter gap, at another speed): for the policy the estimate is the better
    /// guess, but the envelope must hold against either, so it takes the more dangerous of the two.
    /// A reading too low for no reason (a faulty or sign-flipped sensor) costs braking while it
    /// lasts, never a collision. The ego speed is the guard's: our own commands predict it.
    pub fn cautious_values(&self) -> [i32; 3] {
        let lower = |c: &Channel| if c.previous_valid { c.value.min(c.previous) } else { c.value };
        let [ego, lead, gap] = &self.channels;
        [ego.value, lower(lead), lower(gap)]
    }

    /// The last command recorded with [`Guard::commanded`] (mm/s²).
    pub fn last_command(&self) -> i32 {
        self.a_prev
    }

    /// Records the command that was sent this step, for the next step's ego-speed prediction.
    pub fn commanded(&mut self, a_mm: i32) {
        self.a_prev = a_mm;
    }

    /// Checks one frame and updates the channels. Never panics, for any frame.
    ///
    /// Each reading flagged valid is saturated into range (a speed below
    /// −[`MAX_NEGATIVE_SPEED_MM`] is implausible instead), then checked against kinematics:
    ///
    /// 1. ego speed against `v_prev + a_prev` (±[`MAX_EGO_SPEED_SURPRISE_MM`]);
    /// 2. lead speed against its previous value (±[`MAX_LEAD_SPEED_STEP_MM`]);
    /// 3. gap against `d_prev + v_lead − v` (±[`MAX_GAP_SURPRISE_MM`]), with the lead reading if it
    ///    passed 2, so that a gap/speed inconsistency is blamed on the gap; without a lead reading
    ///    the lead may have changed speed, and the bound widens by [`MAX_LEAD_SPEED_STEP_MM`].
    ///
    /// Two rules catch stuck sensors, whose readings stay plausible: a reading repeated exactly
    /// while its estimate moved on by more than [`STUCK_MARGIN`] (in one frame or summed over the
    /// frames it has repeated) is implausible, and a lead reading repeated exactly while the gap
    /// moves as only a changed lead speed explains (by more than [`MAX_GAP_SURPRISE_MM`] in one
    /// frame, or [`STUCK_DRIFT_MM`] summed) is blamed (not the gap).
    ///
    /// A channel that is invalid or implausible is estimated: `v = max(0, v_prev + a_prev)`,
    /// `v_lead = v + (d − d_prev)` when the gap is good (else its previous value),
    /// `d = d_prev + v_lead − v` (and, before any ego reading, `v = v_lead − (d − d_prev)`). An
    /// estimate made from accepted readings of the other channels is exact in this plant and does
    /// not age; one made from estimates ages. An exact estimate is never overruled; a channel whose
    /// estimate has aged and that was rejected for [`RECKON_STEPS`] steps in a row is re-acquired
    /// when two successive readings agree with each other by the same rules (the estimate may have
    /// drifted). After [`RECKON_STEPS`] steps of aged estimates, the verdict is a fallback (see
    /// [`SAFE_ACTION_MM`]), flagged `safe_action`. Not detected: a stuck reading whose channel
    /// truly moves by less than [`STUCK_MARGIN`] in all (for the lead: moves the gap by less
    /// than [`STUCK_DRIFT_MM`]), and a slow drift within the bounds.
    pub fn check(&mut self, f: &SensorFrame) -> (Verdict, GuardReport) {
        let mut rep = GuardReport::default();
        let mut r = saturate(f, &mut rep);
        let v = self.check_ego(&mut r, &mut rep);
        self.check_stuck_lead(&mut r, &mut rep, v);
        self.check_gap(&mut r, &mut rep, v);
        self.estimate(f, &r, v);
        self.faults.held = self.faults.held.saturating_add(rep.held.into());
        self.faults.saturated = self.faults.saturated.saturating_add(rep.saturated.into());
        self.faults.implausible = self.faults.implausible.saturating_add(rep.implausible.into());
        (self.verdict(&mut rep), rep)
    }

    /// Checks the two speeds (steps 1 and 2) and returns the ego speed the other checks use:
    /// the reading, or its estimate.
    fn check_ego(&self, r: &mut Readings, rep: &mut GuardReport) -> i32 {
        let [ego, lead, gap] = &self.channels;
        let x = r.x;
        let v_pred = ego.value.saturating_add(self.a_prev).max(0);
        // Once seen, the ego's estimate never ages (it is exact: our own commands, or the lead
        // and the gap), so it is never re-acquired: no agreement with a predecessor overrules it.
        let never_reacquired = i32::MAX;
        if r.ok[EGO] {
            r.drift[EGO] = ego.drift_after(x[EGO], x[EGO] - v_pred);
            if ego.implausible(x[EGO], x[EGO] - v_pred, never_reacquired, MAX_EGO_SPEED_SURPRISE_MM, r.drift[EGO]) {
                reject(r, rep, EGO);
            }
        }
        let lead_step = (x[LEAD] - lead.value, x[LEAD] - lead.previous);
        if r.ok[LEAD] {
            r.drift[LEAD] = lead.drift_after(x[LEAD], lead_step.0);
            if lead.implausible(x[LEAD], lead_step.0, lead_step.1, MAX_LEAD_SPEED_STEP_MM, r.drift[LEAD]) {
                reject(r, rep, LEAD);
            }
        }
        if r.ok[EGO] {
            x[EGO]
        } else if r.drift[EGO] != 0 {
            // Caught stuck: the reading less the motion it missed while it repeated.
            x[EGO].saturating_sub(r.drift[EGO]).clamp(0, SPEED_MAX_MM)
        } else if let Some(step) = self.gap_step(r).filter(|_| !ego.seen && r.ok[LEAD] && gap.seen) {
            // Before any ego reading, the other two channels give it: v = v_lead − (d − d_prev).
            x[LEAD].saturating_sub(step).clamp(0, SPEED_MAX_MM)
        } else {
            v_pred
        }
    }

    /// A lead reading frozen at its previous value while the gap moves in a way that only a
    /// changed lead speed explains is a stuck lead sensor: blame the lead, not the gap, so that
    /// the gap reconstructs it. Either in one step (the gap is off the repeated speed's
    /// prediction by more than [`MAX_GAP_SURPRISE_MM`], within a lead's change of speed), or
    /// over the frames the reading has repeated (the gap is off by more than [`STUCK_DRIFT_MM`]
    /// in all: a lead that changed speed slowly behind a stuck sensor).
    fn check_stuck_lead(&self, r: &mut Readings, rep: &mut GuardReport, v: i32) {
        let [_, lead, gap] = &self.channels;
        let x = r.x;
        if r.ok[LEAD] && r.ok[GAP] && lead.seen && gap.seen && lead.frozen(x[LEAD]) && !gap.frozen(x[GAP]) {
            let signed = x[GAP].saturating_sub(gap_after(gap.value, x[LEAD], v));
            let err = signed.saturating_abs();
            r.lead_gap_drift = if gap.exact() { self.lead_gap_drift.saturating_add(signed) } else { 0 };
            let one_step = err > MAX_GAP_SURPRISE_MM;
            let slow = r.lead_gap_drift.saturating_abs() > STUCK_DRIFT_MM;
            if (one_step || slow) && err <= MAX_GAP_SURPRISE_MM + MAX_LEAD_SPEED_STEP_MM {
                reject(r, rep, LEAD);
            }
        }
    }

    /// Checks the gap (step 3) against both speeds.
    fn check_gap(&self, r: &mut Readings, rep: &mut GuardReport, v: i32) {
        let [_, lead, gap] = &self.channels;
        let x = r.x;
        let lead_guess = if r.ok[LEAD] { x[LEAD] } else { lead.value };
        let d_pred = gap_after(gap.value, lead_guess, v);
        let d_self = gap_after(gap.previous, lead_guess, v);
        // Without a lead reading, the lead may have changed speed by up to MAX_LEAD_SPEED_STEP_MM
        // since the value `d_pred` uses: a gap that moved by that much more is still plausible
        // (and is what reconstructs the lead speed below).
        let limit = if r.ok[LEAD] { MAX_GAP_SURPRISE_MM } else { MAX_GAP_SURPRISE_MM + MAX_LEAD_SPEED_STEP_MM };
        if r.ok[GAP] {
            let against_estimate = x[GAP].saturating_sub(d_pred);
            r.drift[GAP] = gap.drift_after(x[GAP], against_estimate);
            if gap.implausible(x[GAP], against_estimate, x[GAP].saturating_sub(d_self), limit, r.drift[GAP]) {
                reject(r, rep, GAP);
            }
        }
    }

    /// The gap's change since the last step, when the gap reading is accepted and its
    /// predecessor is exact (a reading, or estimates from readings only): only then does the
    /// change give a speed. A step from an aged estimate would turn the estimate's drift into a
    /// bogus lead speed, which the guard would then trust.
    fn gap_step(&self, r: &Readings) -> Option<i32> {
        let gap = &self.channels[GAP];
        (r.ok[GAP] && gap.exact()).then(|| r.x[GAP].saturating_sub(gap.value))
    }

    /// Takes the accepted readings, estimates the rest, and ages the estimates that do not
    /// follow from accepted readings.
    fn estimate(&mut self, f: &SensorFrame, r: &Readings, v: i32) {
        let (x, ok) = (r.x, r.ok);
        let lead = match (ok[LEAD], self.gap_step(r)) {
            (true, _) => x[LEAD],
            (false, Some(step)) => v.saturating_add(step).clamp(0, SPEED_MAX_MM),
            (false, None) => self.channels[LEAD].value,
        };
        let d = if ok[GAP] {
            x[GAP]
        } else if r.drift[GAP] != 0 {
            // Caught stuck: the reading less the motion it missed while it repeated.
            x[GAP].saturating_sub(r.drift[GAP]).clamp(0, GAP_MAX_MM)
        } else {
            gap_after(self.channels[GAP].value, lead, v).clamp(0, GAP_MAX_MM)
        };
        let estimate = [v, lead, d];
        // An estimate is exact (in this plant) when the channels it comes from were accepted, so
        // it does not age: the ego speed from our own command (or from lead and gap), the lead
        // speed from ego and gap, the gap from both speeds.
        // The gap's step gives a speed only from an exact predecessor (see `gap_step`).
        let gap_exact = self.channels[GAP].exact();
        let supported = [
            self.channels[EGO].seen || (ok[LEAD] && ok[GAP] && gap_exact),
            ok[EGO] && ok[GAP] && gap_exact,
            ok[EGO] && ok[LEAD],
        ];
        for (c, ch) in self.channels.iter_mut().enumerate() {
            ch.rejected = if ok[c] { 0 } else { ch.rejected.saturating_add(1) };
            if ok[c] {
                ch.stale = 0;
                ch.seen = true;
            } else if supported[c] && (ch.seen || c == EGO) {
                if !ch.seen {
                    // The ego rebuilt from the lead and the gap for the first time: exact, so
                    // its age (the frames nothing gave it) starts over.
                    ch.stale = 0;
                }
                ch.seen = true;
            } else {
                ch.stale = ch.stale.saturating_add(1);
            }
            if ch.seen {
                ch.value = estimate[c];
            }
            ch.previous_valid = f.valid[c];
            ch.previous = x[c];
            // Drift sums over accepted repeats only: once a stuck reading is rejected, its
            // estimate holds the motion it missed, and the next frame's distance says it all.
            ch.drift = if ok[c] { r.drift[c] } else { 0 };
        }
        self.lead_gap_drift = if ok[LEAD] { r.lead_gap_drift } else { 0 };
    }

    /// Trust the values when every channel is fresh; otherwise the fallback of
    /// [`SAFE_ACTION_MM`] (or, with both speeds fresh, matching the lead's speed without ever
    /// accelerating).
    fn verdict(&mut self, rep: &mut GuardReport) -> Verdict {
        let [ego, lead, gap] = &self.channels;
        if ego.fresh() && lead.fresh() && gap.fresh() {
            return Verdict::Trust(self.values());
        }
        rep.safe_action = true;
        self.faults.safe_actions = self.faults.safe_actions.saturating_add(1);
        Verdict::Fallback(if ego.fresh() && lead.fresh() {
            ((lead.value - ego.value) / 2).clamp(-2000, 0)
        } else {
            SAFE_ACTION_MM
        })
    }
}

/// Saturates each reading flagged valid into range; a speed below −[`MAX_NEGATIVE_SPEED_MM`] is
/// implausible (no speed in this plant is negative, beyond sensor noise).
fn saturate(f: &SensorFrame, rep: &mut GuardReport) -> Readings {
    let raw = [f.v, f.v_lead, f.d];
    let hi = [SPEED_MAX_MM, SPEED_MAX_MM, GAP_MAX_MM];
    let mut r = Readings { x: [0; 3], ok: [false; 3], drift: [0; 3], lead_gap_drift: 0 };
    // `0..3`, not `[EGO, LEAD, GAP]`: LLVM keeps a bounds check on an array of indices (a panic
    // path the panic-never image refuses).
    for c in 0..3 {
        if f.valid[c] {
            r.x[c] = raw[c].max(0).min(hi[c]); // not `clamp`: its `min <= max` assert is a panic path
            rep.saturated += u8::from(r.x[c] != raw[c]);
            r.ok[c] = c == GAP || raw[c] >= -MAX_NEGATIVE_SPEED_MM;
            rep.implausible += u8::from(!r.ok[c]);
        } else {
            rep.held += 1;
        }
    }
    r
}

/// Marks a reading implausible.
fn reject(r: &mut Readings, rep: &mut GuardReport, c: usize) {
    r.ok[c] = false;
    rep.implausible += 1;
}

/// The gap one step on from `from`, if the lead drove at `lead` and the ego at `v`.
fn gap_after(from: i32, lead: i32, v: i32) -> i32 {
    from.saturating_add(lead.saturating_sub(v))
}

/// Converts one SI reading to the integer sensor unit (×1000, rounded half away from zero,
/// saturated to `i32`); `None` for NaN or infinity. Host and target use the same `libm` rounding.
pub fn to_milli(x: f32) -> Option<i32> {
    if !x.is_finite() {
        return None;
    }
    let r = libm::roundf(x * 1000.0);
    Some(if r >= i32::MAX as f32 {
        i32::MAX
    } else if r <= i32::MIN as f32 {
        i32::MIN
    } else {
        r as i32
    })
}

/// The sensor frame of a plant observation.
pub fn frame_of(obs: &Observation) -> SensorFrame {
    let [v, v_lead, d] = obs.map(to_milli);
    SensorFrame {
        v: v.unwrap_or(0),
        v_lead: v_lead.unwrap_or(0),
        d: d.unwrap_or(0),
        valid: [v.is_some(), v_lead.is_some(), d.is_some()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        controller::Controller,
        quant::tests::{quantized, toy_policy},
    };
    /// The integer plant the guard models (dt = 1 s): the ego speed takes the last command, the
    /// gap the speed difference. `frame(k, valid)` gives step `k`'s true readings, with the
    /// channels not in `valid` flagged invalid (and garbage in them).
    struct Plant {
        v: i32,
        d: i32,
        lead: fn(usize) -> i32,
    }

    impl Plant {
        fn frame(&mut self, g: &Guard, k: usize, valid: [bool; 3]) -> SensorFrame {
            self.v = (self.v + g.last_command()).max(0);
            let v_lead = (self.lead)(k);
            self.d += v_lead - self.v;
            let pick = |c: usize, x: i32| if valid[c] { x } else { 123_456 };
            SensorFrame { v: pick(EGO, self.v), v_lead: pick(LEAD, v_lead), d: pick(GAP, self.d), valid }
        }

        fn truth(&self, k: usize) -> [i32; 3] {
            [self.v, (self.lead)(k), self.d]
        }
    }

    #[test]
    fn the_cautious_values_are_the_lower_of_value_and_valid_reading() {
        let f = |v, v_lead, d, valid| SensorFrame { v, v_lead, d, valid };
        let mut g = Guard::new();
        g.check(&f(20_000, 20_000, 30_000, [true; 3]));
        g.commanded(0);
        // A vehicle cuts in 12 m ahead at 15 m/s: the gap's jump is implausible (the guard keeps
        // its estimate, d + v_lead − v), the lead speed's is not; the envelope sees the reading.
        let (_, rep) = g.check(&f(20_000, 15_000, 12_000, [true; 3]));
        assert_eq!(rep.implausible, 1);
        assert_eq!(g.values(), [20_000, 15_000, 25_000]);
        assert_eq!(g.cautious_values(), [20_000, 15_000, 12_000]);
        // A reading flagged invalid is no reading; a negative one counts as 0; the ego speed is
        // always the guard's.
        g.commanded(0);
        g.check(&f(25_000, -3_000, 9_000, [true, true, false]));
        let [v, _, gap] = g.values();
        assert_eq!(g.cautious_values(), [v, 0, gap]);
    }

    #[test]
    fn the_fault_counts_are_the_sums_of_the_reports() {
        let mut g = Guard::new();
        let frames = [
            SensorFrame { v: 10_000, v_lead: 10_000, d: 20_000, valid: [true; 3] },
            // one held, one saturated (a gap beyond the largest), none implausible yet
            SensorFrame { v: 10_000, v_lead: 0, d: GAP_MAX_MM + 5, valid: [true, false, true] },
            // two held
            SensorFrame { v: 10_000, v_lead: 0, d: 0, valid: [true, false, false] },
            // a speed below −0.5 m/s: saturated and implausible
            SensorFrame { v: -600, v_lead: 10_000, d: 20_000, valid: [true; 3] },
        ];
        let want = [(0, 0, 0), (1, 1, 1), (2, 0, 0), (0, 1, 1)];
        let (mut held, mut saturated, mut implausible) = (0u32, 0u32, 0u32);
        for (f, (h, s, i)) in frames.iter().zip(want) {
            let (_, rep) = g.check(f);
            assert_eq!((rep.held, rep.saturated), (h, s), "{f:?}");
            assert!(rep.implausible >= i, "{f:?}: {rep:?}");
            held += u32::from(rep.held);
            saturated += u32::from(rep.saturated);
            implausible += u32::from(rep.implausible);
            assert_eq!((g.faults.held, g.faults.saturated, g.faults.implausible), (held, saturated, implausible));
        }
        assert!(g.faults.held == 3 && g.faults.saturated == 2 && g.faults.implausible >= 2, "{:?}", g.faults);
    }

    #[test]
    fn the_fallbacks_are_the_safe_brake_or_matching_the_lead() {
        // Ego and gap lost, lead speed read: the ego is estimated exactly from the commands, but
        // the gap ages; after RECKON_STEPS steps the fallback matches the lead without ever
        // accelerating: (v_lead − v) / 2 = (10 − 12) / 2 m/s², never above 0.
        let mut g = Guard::new();
        let mut p = Plant { v: 12_000, d: 40_000, lead: |_| 10_000 };
        g.check(&p.frame(&g, 0, [true; 3]));
        for k in 1..=RECKON_STEPS as usize {
            let (verdict, rep) = g.check(&p.frame(&g, k, [false, true, false]));
            assert!(matches!(verdict, Verdict::Trust(_)) && !rep.safe_action, "step {k}");
        }
        let (verdict, rep) = g.check(&p.frame(&g, 21, [false, true, false]));
        assert_eq!((verdict, rep.safe_action, g.faults.safe_actions), (Verdict::Fallback(-1_000), true, 1));
        // Lead and gap lost: the lead speed cannot be rebuilt and ages; then the safe brake.
        let mut g = Guard::new();
        let mut p = Plant { v: 12_000, d: 40_000, lead: |_| 10_000 };
        g.check(&p.frame(&g, 0, [true; 3]));
        let verdicts: Vec<Verdict> =
            (1..=RECKON_STEPS as usize + 1).map(|k| g.check(&p.frame(&g, k, [true, false, false])).0).collect();
        assert!(verdicts[..RECKON_STEPS as usize].iter().all(|v| matches!(v, Verdict::Trust(_))));
        assert_eq!(verdicts[RECKON_STEPS as usize], Verdict::Fallback(SAFE_ACTION_MM));
        assert_eq!(SAFE_ACTION_MM, -1_500);
    }

    /// The frame of a steady follow: both at 10 m/s, 20 m apart (sensor units).
    const STEADY: SensorFrame = SensorFrame { v: 10_000, v_lead: 10_000, d: 20_000, valid: [true; 3] };

    #[test]
    fn the_stuck_rules_fire_just_past_their_thresholds() {
        // An ego reading repeated while the last command says it moved by `a`: stuck past
        // STUCK_MARGIN (50 mm/s), not at it.
        for (a, stuck) in [(STUCK_MARGIN, false), (STUCK_MARGIN + 1, true)] {
            let mut g = Guard::new();
            g.check(&STEADY);
            g.commanded(a);
            let (_, rep) = g.check(&STEADY);
            // (Once the ego is rejected, the repeated gap is off its prediction too.)
            assert_eq!(rep.implausible > 0, stuck, "a {a}: {rep:?}");
        }
        // A lead reading repeated while the gap drifts by 250 mm a step (a lead 0.25 m/s faster
        // behind a stuck sensor): the drift sums to STUCK_DRIFT_MM (500) in two steps, past it
        // in three, and only then is the lead blamed.
        let mut g = Guard::new();
        g.check(&STEADY);
        let blamed: Vec<u8> =
            (1..=3).map(|k| g.check(&SensorFrame { d: STEADY.d + 250 * k, ..STEADY }).1.implausible).collect();
        assert_eq!(blamed, [0, 0, 1]);
        // The same with the gap's estimate aged (gap and lead lost for two frames, then the
        // lead back), so that no drift is summed: a gap off the repeated lead speed's prediction
        // by more than MAX_GAP_SURPRISE_MM in one frame blames the lead, by exactly that not.
        for (off, blamed) in [(MAX_GAP_SURPRISE_MM, 0), (MAX_GAP_SURPRISE_MM + 1, 1)] {
            let mut g = Guard::new();
            g.check(&STEADY);
            for valid in [[true, false, false], [true, false, false], [true, true, false]] {
                g.check(&SensorFrame { valid, ..STEADY });
            }
            let (_, rep) = g.check(&SensorFrame { d: STEADY.d + off, ..STEADY });
            assert_eq!(rep.implausible, blamed, "off {off}: {rep:?}");
        }
    }

    #[test]
    fn an_ego_never_read_is_rebuilt_from_the_lead_and_the_gap() {
        // No ego reading from the start; lead speed and gap read. The first frame gives no gap
        // step yet (the fallback: the ego is unknown); from the second, v = v_lead − (d − d_prev)
        // is exact, the ego channel counts as seen and the policy runs on the true values.
        let mut g = Guard::new();
        let mut p = Plant { v: 12_000, d: 40_000, lead: |k| 10_000 + 100 * k as i32 };
        let (first, _) = g.check(&p.frame(&g, 0, [false, true, true]));
        assert_eq!(first, Verdict::Fallback(SAFE_ACTION_MM));
        for k in 1..5 {
            let (verdict, rep) = g.check(&p.frame(&g, k, [false, true, true]));
            assert_eq!((verdict, rep.held, rep.implausible), (Verdict::Trust(p.truth(k)), 1, 0), "step {k}");
        }
    }

    /// Five clean frames behind a lead at 10 m/s, which from step 5 speeds up by 0.3 m/s a step,
    /// then lead speed and gap lost until step `lost_until`: the guard, and the plant at that step.
    fn lose_lead_and_gap(lost_until: usize) -> (Guard, Plant) {
        let mut g = Guard::new();
        let lead = |k: usize| if k < 5 { 10_000 } else { 10_000 + 300 * (k as i32 - 5) };
        let mut p = Plant { v: 10_000, d: 60_000, lead };
        for k in 0..5 {
            assert!(matches!(g.check(&p.frame(&g, k, [true; 3])).0, Verdict::Trust(_)));
        }
        for k in 5..lost_until {
            g.check(&p.frame(&g, k, [true, false, false]));
        }
        (g, p)
    }

    #[test]
    fn a_gap_step_gives_the_lead_speed_only_from_an_exact_predecessor() {
        // Lead speed and gap lost for 4 steps while the lead speeds up: both estimates age (the
        // gap's by 3 m, within what a lost lead allows). The gap comes back first: its step from
        // the aged estimate would give a bogus lead speed, so the lead keeps its aged value; one
        // frame later the gap's predecessor is a reading, its step gives the lead speed exactly,
        // and every value is the truth again.
        let (mut g, mut p) = lose_lead_and_gap(9);
        let aged_lead = g.values()[LEAD];
        assert_eq!(aged_lead, 10_000);
        let (_, rep) = g.check(&p.frame(&g, 9, [true, false, true]));
        assert_eq!((rep.held, rep.implausible), (1, 0), "{rep:?}");
        assert_eq!(g.values(), [p.truth(9)[EGO], aged_lead, p.truth(9)[GAP]]);
        let (verdict, _) = g.check(&p.frame(&g, 10, [true, false, true]));
        assert_eq!((verdict, g.values()), (Verdict::Trust(p.truth(10)), p.truth(10)));
    }

    #[test]
    fn a_lost_pair_is_reacquired_when_its_readings_agree_again() {
        // Lead speed and gap lost for 30 steps while the lead keeps speeding up: the lead
        // estimate stays where it was. Back, the lead reading is 9 m/s off its aged estimate
        // (more than a lead changes in a step): rejected, then re-acquired as soon as a reading
        // agrees with its predecessor; the values are exact again and the policy runs.
        let (mut g, mut p) = lose_lead_and_gap(35);
        let (back, rep) = g.check(&p.frame(&g, 35, [true; 3]));
        assert!(rep.implausible >= 1 && back != Verdict::Trust(p.truth(35)), "{back:?} {rep:?}");
        let (again, rep) = g.check(&p.frame(&g, 36, [true; 3]));
        assert_eq!((again, rep.implausible), (Verdict::Trust(p.truth(36)), 0), "{rep:?}");
        assert_eq!(g.values(), p.truth(36));
    }

    #[test]
    fn guard_holds_saturates_and_falls_back_to_the_safe_action() {
        let q = quantized(&toy_policy());
        let mut c = Controller::new(&q, None);
        // no valid reading yet: safe action
        let (a, rep) = c.step(&SensorFrame { valid: [false; 3], ..Default::default() });
        assert_eq!((a, rep.safe_action), (SAFE_ACTION_MM, true));
        let good = SensorFrame { v: 10_000, v_lead: 10_000, d: 17_500, valid: [true; 3] };
        let (a_good, rep) = c.step(&good);
        assert!(!rep.safe_action && a_good.abs() <= 2000);
        // a dropped gap with both speeds good is dead-reckoned exactly, indefinitely
        let lost_gap = SensorFrame { valid: [true, true, false], d: i32::MIN, ..good };
        for _ in 0..2 * RECKON_STEPS {
            let (_, rep) = c.step(&SensorFrame {
                v: c.guard.values()[0] + c.guard.last_command(),
                v_lead: c.guard.values()[0] + c.guard.last_command(),
                ..lost_gap
            });
            assert_eq!((rep.held, rep.safe_action), (1, false));
        }
        // gap and lead speed both lost: the estimates age, and within RECKON_STEPS + 1 steps a fallback
        let lost_two = SensorFrame { valid: [true, false, false], ..lost_gap };
        let first_fallback = (1..=RECKON_STEPS as usize + 1).find(|_| {
            c.step(&SensorFrame { v: c.guard.values()[0] + c.guard.last_command(), ..lost_two }).1.safe_action
        });
        assert!(first_fallback.is_some_and(|k| k > RECKON_STEPS as usize / 2), "{first_fallback:?}");
        assert_eq!(c.guard.faults.safe_actions, 2);
        // out-of-range readings saturate
        let (_, rep) = c.step(&SensorFrame { v: -5, v_lead: i32::MAX, d: i32::MIN, valid: [true; 3] });
        assert_eq!(rep.saturated, 3);
        // any frame at all: bounded action, no panic
        for v in [i32::MIN, -1, 0, 1, i32::MAX] {
            for valid in [[true; 3], [false, true, true]] {
                let (a, _) = c.step(&SensorFrame { v, v_lead: v, d: v, valid });
                assert!(a.abs() <= 2000);
            }
        }
    }

    #[test]
    fn implausible_jumps_are_held_like_dropouts() {
        let q = quantized(&toy_policy());
        let mut c = Controller::new(&q, None);
        let good = SensorFrame { v: 10_000, v_lead: 10_000, d: 17_500, valid: [true; 3] };
        let (a_good, _) = c.step(&good);
        // the plant integrates the command: the next ego speed is v + a
        let v1 = 10_000 + a_good;
        let d1 = 17_500 + (10_000 - v1);
        // a gap spike of +80 m is not what d + v_lead - v predicts: rejected and dead-reckoned
        let (_, rep) = c.step(&SensorFrame { v: v1, d: d1 + 80_000, ..good });
        assert_eq!((rep.implausible, rep.safe_action, c.guard.values()[2]), (1, false, d1));
        // a lost lead speed is recovered exactly from the gap's change
        let v2 = v1 + c.guard.last_command();
        let d2 = d1 + (11_000 - v2);
        let (_, rep) = c.step(&SensorFrame { v: v2, v_lead: 0, d: d2, valid: [true, false, true] });
        assert_eq!((rep.held, c.guard.values()[1]), (1, 11_000));
        // an ego-speed reading 5 m/s off v + a is rejected, and v + a used instead
        let v3 = v2 + c.guard.last_command();
        let (_, rep) = c.step(&SensorFrame { v: v3 + 5_000, v_lead: 11_000, d: d2 + 11_000 - v3, ..good });
        assert_eq!((rep.implausible, c.guard.values()[0]), (1, v3));
    }

    /// The plant in sensor units: `v ← max(0, v + a)`, `d ← d + (v_lead − v)`, as `Env::step` does.
    struct IntPlant {
        v: i32,
        d: i32,
    }

    impl IntPlant {
        fn frame(&mut self, a: i32, lead: i32) -> SensorFrame {
            self.v = (self.v + a).max(0);
            self.d += lead - self.v;
            SensorFrame { v: self.v, v_lead: lead, d: self.d, valid: [true; 3] }
        }
    }

    #[test]
    fn lost_stuck_and_sign_flipped_readings_are_rebuilt_from_the_other_channels() {
        let q = quantized(&toy_policy());
        let mut c = Controller::new(&q, None);
        let mut plant = IntPlant { v: 10_000, d: 200_000 };
        let (mut a, _) = c.step(&SensorFrame { v: 10_000, v_lead: 10_000, d: 200_000, valid: [true; 3] });
        // (true lead speed, what the sensors report instead) per step; after every step the
        // controller's view must be the truth.
        type Fault = fn(SensorFrame, i32) -> SensorFrame;
        let steps: [(i32, Fault, u8); 9] = [
            // the lead reading is lost while the lead brakes by 5 m/s: the gap is still plausible
            (5_000, |f, _| SensorFrame { valid: [true, false, true], ..f }, 0),
            (5_000, |f, _| f, 0),
            // the lead sensor sticks at 5 m/s while the lead speeds up
            (8_000, |f, _| SensorFrame { v_lead: 5_000, ..f }, 1),
            (9_000, |f, _| SensorFrame { v_lead: 5_000, ..f }, 1),
            (9_000, |f, _| f, 0),
            // the ego sensor sticks while the command moves the ego
            (9_000, |f, stuck_v| SensorFrame { v: stuck_v, ..f }, 2),
            (9_000, |f, stuck_v| SensorFrame { v: stuck_v, ..f }, 2),
            // a sign-flipped lead speed below the lead's step bound
            (6_000, |f, _| SensorFrame { v_lead: -f.v_lead, ..f }, 1),
            (6_000, |f, _| f, 0),
        ];
        let mut stuck_v = 0;
        for (k, (lead, fault, rejected)) in steps.into_iter().enumerate() {
            if rejected != 2 {
                stuck_v = plant.v;
            }
            let moved = a.abs() > STUCK_MARGIN;
            let frame = fault(plant.frame(a, lead), stuck_v);
            let rep;
            (a, rep) = c.step(&frame);
            assert_eq!(c.guard.values(), [plant.v, lead, plant.d], "step {k}: {frame:?}");
            let expected = match rejected {
                2 => u8::from(moved), // a frozen ego reading is only wrong when the ego moved
                r => r,
            };
            assert_eq!((rep.implausible, rep.safe_action), (expected, false), "step {k}: {frame:?}");
        }
        // a little below zero is standstill noise and saturates; further below is a fault
        let mut c = Controller::new(&q, None);
        let (_, rep) = c.step(&SensorFrame { v: -300, v_lead: -9_000, d: 17_500, valid: [true; 3] });
        assert_eq!((rep.saturated, rep.implausible), (2, 1));
    }

    #[test]
    fn stuck_readings_of_slowly_moving_channels_are_caught_per_channel() {
        // Each channel in turn sticks while the truth moves by less than any one-frame bound
        // (ego +20 mm/s per step, lead +100 mm/s, gap −20 mm): the summed drift catches it within
        // a few frames, and from then on the guard's view is the truth, rebuilt from the others.
        for stuck in [EGO, LEAD, GAP] {
            let mut g = Guard::new();
            let mut plant = IntPlant { v: 10_000, d: 20_000 };
            let a = if stuck == EGO { 20 } else { 0 };
            let mut lead = if stuck == GAP { 9_980 } else { 10_000 };
            let (mut frozen, mut caught) = (None, None);
            for k in 0..12 {
                if stuck == LEAD {
                    lead += 100;
                }
                let mut f = plant.frame(a, lead);
                if k >= 2 {
                    let value = *frozen.get_or_insert([f.v, f.v_lead, f.d][stuck]);
                    match stuck {
                        EGO => f.v = value,
                        LEAD => f.v_lead = value,
                        _ => f.d = value,
                    }
                }
                let (verdict, rep) = g.check(&f);
                g.commanded(a);
                assert!(matches!(verdict, Verdict::Trust(_)), "channel {stuck} frame {k}");
                if rep.implausible > 0 && caught.is_none() {
                    caught = Some(k);
                }
                if caught.is_some() {
                    assert_eq!(g.values(), [plant.v, lead, plant.d], "channel {stuck} frame {k}");
                }
            }
            assert!(caught.is_some_and(|k| (3..=6).contains(&k)), "channel {stuck}: caught at {caught:?}");
        }
        // A reading that repeats while its channel truly stays put is no fault.
        let mut g = Guard::new();
        for _ in 0..10 {
            let (_, rep) = g.check(&SensorFrame { v: 10_000, v_lead: 10_000, d: 20_000, valid: [true; 3] });
            assert_eq!(rep, GuardReport::default());
        }
    }

    #[test]
    fn a_biased_reading_never_overrules_an_exact_estimate() {
        // From step 5 the lead sensor reads 10 m/s fast (more than a lead changes in a step),
        // consistently with itself. Ego speed and gap are read, so the lead speed rebuilt from
        // them is exact and does not age: the biased readings are rejected for good, however
        // long they agree with each other (re-acquisition is for aged estimates only).
        let mut g = Guard::new();
        let mut p = Plant { v: 10_000, d: 40_000, lead: |k| 10_000 + 100 * k as i32 };
        for k in 0..5 {
            g.check(&p.frame(&g, k, [true; 3]));
        }
        for k in 5..5 + 2 * RECKON_STEPS as usize {
            let f = p.frame(&g, k, [true; 3]);
            let (verdict, rep) = g.check(&SensorFrame { v_lead: f.v_lead + 10_000, ..f });
            assert_eq!((verdict, rep.implausible), (Verdict::Trust(p.truth(k)), 1), "step {k}");
        }
    }

    #[test]
    fn an_ego_rebuilt_from_the_lead_and_the_gap_is_exact_and_never_overruled() {
        // Nothing read for three frames, then the lead speed and the gap: from their second
        // frame the ego speed they give is exact, and its age starts over. An ego reading that
        // then comes back 3 m/s off (consistently: a miscalibrated sensor, read while the ego
        // speeds up, so not a stuck one) is rejected for good.
        let mut g = Guard::new();
        let mut p = Plant { v: 10_000, d: 40_000, lead: |k| 10_000 + 100 * k as i32 };
        for k in 0..3 {
            g.check(&p.frame(&g, k, [false; 3]));
        }
        for k in 3..5 {
            g.check(&p.frame(&g, k, [false, true, true]));
        }
        g.commanded(100);
        for k in 5..5 + 2 * RECKON_STEPS as usize {
            let f = p.frame(&g, k, [true; 3]);
            let (verdict, rep) = g.check(&SensorFrame { v: f.v + 3_000, ..f });
            g.commanded(100);
            assert_eq!((verdict, rep.implausible), (Verdict::Trust(p.truth(k)), 1), "step {k}");
        }
    }

    #[test]
    fn a_lost_ego_reading_is_predicted_from_the_command_once_the_ego_was_read() {
        // Once the ego speed has been read, a lost ego reading is `v_prev + a_prev` (exact in
        // this plant). The lead speed and the gap would give it too, `v_lead − (d − d_prev)`,
        // but a gap reading carries its own error (here 1 m, within the gap's bound), which
        // must not move the ego speed.
        let mut g = Guard::new();
        g.check(&STEADY);
        g.commanded(300);
        let d = STEADY.d + 10_100 - 10_300 + 1_000;
        let (_, rep) = g.check(&SensorFrame { v: 0, v_lead: 10_100, d, valid: [false, true, true] });
        assert_eq!((rep.held, rep.implausible), (1, 0), "{rep:?}");
        assert_eq!(g.values(), [10_300, 10_100, d]);
    }

    #[test]
    fn nan_and_infinite_readings_become_invalid_channels() {
        let f = frame_of(&[f32::NAN, f32::INFINITY, 12.3456]);
        assert_eq!(f.valid, [false, false, true]);
        assert_eq!(f.d, 12_346);
        assert_eq!(to_milli(-0.0005), Some(-1));
        assert_eq!(to_milli(1e30), Some(i32::MAX));
    }
}
