//! Post-training quantisation of the f32 actor into an integer-only policy (SPEC 8), and the
//! firmware controller that runs it behind a sensor guard.
//!
//! * [`infer`]: the integer inference path, free of any float type.
//! * [`Calibration`]: the largest magnitudes of the inputs and of each layer's activations seen
//!   over a set of observations (the host takes them from closed-loop rollouts of the float
//!   policy).
//! * [`quantize`]: weights to `i8` per output channel, biases to `i32`, scales to integer
//!   multipliers and shifts. This part uses floats; it runs on the host once.
//! * [`Controller`]: sensor validation, the quantised forward pass and the safe action.
//!
//! Scales: an input feature `i` maps `[-m_i, m_i]` (the calibrated maximum times
//! [`HEADROOM`]) onto `±32767`; likewise each hidden layer's post-ReLU output. Input scales are
//! folded into the first layer's weights before they are quantised, so one accumulator scale
//! per output channel remains. Values beyond the calibrated range saturate.

pub mod infer;

pub use infer::{QDense, QMlp, Requant, tanh_q15};

use crate::{
    Error,
    dynamics::{A_MAX, Observation},
    model::{self, Header, Metadata, NumberFormat},
    policy::{Dense, Mlp},
};

/// Calibrated ranges are widened by this factor before they become scales.
pub const HEADROOM: f32 = 1.25;

/// The largest absolute values seen per input feature and per hidden layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration<const IN: usize> {
    /// Per input feature (SI units).
    pub input: [f32; IN],
    /// First hidden layer, after ReLU.
    pub hidden1: f32,
    /// Second hidden layer, after ReLU.
    pub hidden2: f32,
    /// Observations seen.
    pub count: u64,
}

impl<const IN: usize> Default for Calibration<IN> {
    fn default() -> Self {
        Calibration { input: [0.0; IN], hidden1: 0.0, hidden2: 0.0, count: 0 }
    }
}

impl<const IN: usize> Calibration<IN> {
    /// Records one observation's input and activation magnitudes under `mlp`.
    pub fn observe<const H1: usize, const H2: usize, const OUT: usize>(
        &mut self,
        mlp: &Mlp<IN, H1, H2, OUT>,
        x: &[f32; IN],
    ) {
        for (m, v) in self.input.iter_mut().zip(x) {
            *m = libm::fmaxf(*m, libm::fabsf(*v));
        }
        let mut h1 = [0.0; H1];
        mlp.l1.forward(x, &mut h1);
        let mut h2 = [0.0; H2];
        let h1 = h1.map(|v| libm::fmaxf(v, 0.0));
        mlp.l2.forward(&h1, &mut h2);
        self.hidden1 = h1.iter().fold(self.hidden1, |m, &v| libm::fmaxf(m, v));
        self.hidden2 = h2.iter().fold(self.hidden2, |m, &v| libm::fmaxf(m, v));
        self.count += 1;
    }
}

/// The integer multiplier and shift closest to the real factor `r > 0`: `r ≈ M / 2^s`,
/// `M ∈ [2^30, 2^31)`.
pub fn requant_of(r: f64) -> Result<Requant, Error> {
    if r == 0.0 {
        return Ok(Requant { multiplier: 0, shift: 31 });
    }
    if !(r.is_finite() && r > 0.0) {
        return Err(Error::BadWeights);
    }
    let mut s: i32 = 0;
    let mut m = r;
    while m < (1u64 << 30) as f64 {
        m *= 2.0;
        s += 1;
    }
    while m >= (1u64 << 31) as f64 {
        m /= 2.0;
        s -= 1;
    }
    let mut mi = libm::round(m) as i64;
    if mi == 1i64 << 31 {
        mi >>= 1;
        s -= 1;
    }
    if !(1..=62).contains(&s) {
        return Err(Error::BadWeights);
    }
    Ok(Requant { multiplier: mi as i32, shift: s as u8 })
}

fn round_i32(x: f64, limit: i32) -> Result<i32, Error> {
    let r = libm::round(x);
    if !r.is_finite() || libm::fabs(r) > limit as f64 { Err(Error::BadWeights) } else { Ok(r as i32) }
}

/// Quantises one layer whose input has per-feature scales `s_in` (SI units per LSB) and whose
/// output goes to scale `s_out` (per LSB). Returns the layer.
fn quantize_dense<const I: usize, const O: usize>(
    d: &Dense<I, O>,
    s_in: &[f64; I],
    s_out: f64,
    q: &mut QDense<I, O>,
) -> Result<(), Error> {
    for o in 0..O {
        // Fold the input scales into the row, then pick the row's weight scale.
        let row: [f64; I] = core::array::from_fn(|i| d.weight[o][i] as f64 * s_in[i]);
        let max = row.iter().fold(0.0f64, |m, w| libm::fmax(m, libm::fabs(*w)));
        let s_w = if max > 0.0 { max / 127.0 } else { 1.0 };
        for (qw, w) in q.weight[o].iter_mut().zip(&row) {
            *qw = round_i32(w / s_w, 127)? as i8;
        }
        // Accumulator scale = s_w (the input scales are folded in).
        q.bias[o] = round_i32(d.bias[o] as f64 / s_w, infer::BIAS_MAX)?;
        q.requant[o] = requant_of(s_w / s_out)?;
    }
    Ok(())
}

/// Post-training quantisation of `mlp` with the ranges in `cal`.
pub fn quantize<const IN: usize, const H1: usize, const H2: usize, const OUT: usize>(
    mlp: &Mlp<IN, H1, H2, OUT>,
    cal: &Calibration<IN>,
    q: &mut QMlp<IN, H1, H2, OUT>,
) -> Result<(), Error> {
    if !mlp.is_finite() {
        return Err(Error::BadWeights);
    }
    let act = infer::ACT_MAX as f64;
    let scale = |m: f32| if m > 0.0 { HEADROOM as f64 * m as f64 / act } else { 1.0 / act };
    // Inputs: raw sensors are in mm (1e-3 SI units); the activation has scale s_x.
    let s_x: [f64; IN] = core::array::from_fn(|i| scale(cal.input[i]));
    for (r, s) in q.input.iter_mut().zip(&s_x) {
        *r = requant_of(1e-3 / s)?;
    }
    let s_h1 = scale(cal.hidden1);
    let s_h2 = scale(cal.hidden2);
    quantize_dense(&mlp.l1, &s_x, s_h1, &mut q.l1)?;
    quantize_dense(&mlp.l2, &[s_h1; H1], s_h2, &mut q.l2)?;
    quantize_dense(&mlp.l3, &[s_h2; H2], 1.0 / (1u32 << infer::TANH_IN_FRAC_BITS) as f64, &mut q.l3)?;
    q.action_scale_mm = round_i32(mlp.action_scale as f64 * 1000.0, 1 << 16)?;
    Ok(())
}

impl<const IN: usize, const H1: usize, const H2: usize, const OUT: usize> QMlp<IN, H1, H2, OUT> {
    /// The shapes of this policy type.
    pub const SHAPE: model::Shape = model::Shape::new(IN, H1, H2, OUT);

    /// Encodes this policy as a quantised model file. The header's `action_scale` records the
    /// float scale (m/s²) for reference; inference uses `action_scale_mm`.
    ///
    /// Tensors: input multipliers (`i32[IN]`), input shifts (`i8[IN]`), then per layer the
    /// weights (`i8[O][I]`), biases (`i32[O]`), multipliers (`i32[O]`), shifts (`i8[O]`), and
    /// last the output scale (`i32[1]`, mm/s²).
    pub fn encode(&self, meta: &Metadata<'_>, buf: &mut [u8]) -> Result<usize, Error> {
        let header = Header {
            number_format: NumberFormat::Q8,
            shape: Self::SHAPE,
            action_scale: self.action_scale_mm as f32 / 1000.0,
            metadata: *meta,
        };
        let mut w = model::Writer::begin(buf, &header)?;
        w.blob_i32(&self.input.map(|r| r.multiplier));
        w.blob_i8(&self.input.map(|r| r.shift as i8));
        encode_dense(&mut w, &self.l1);
        encode_dense(&mut w, &self.l2);
        encode_dense(&mut w, &self.l3);
        w.blob_i32(&[self.action_scale_mm]);
        w.finish()
    }

    /// Encodes into a `Vec`.
    #[cfg(feature = "alloc")]
    pub fn to_model_bytes(&self, meta: &Metadata<'_>) -> Result<alloc::vec::Vec<u8>, Error> {
        model::encode_to_vec(|buf| self.encode(meta, buf))
    }

    /// Decodes a quantised model file into `self` without allocating.
    pub fn decode_into<'a>(&mut self, bytes: &'a [u8]) -> Result<Header<'a>, Error> {
        let (header, mut blobs) = model::parse(bytes)?;
        header.expect(NumberFormat::Q8, Self::SHAPE)?;
        let mut mult = [0i32; IN];
        let mut shift = [0i8; IN];
        blobs.read_i32(&mut mult)?;
        blobs.read_i8(&mut shift)?;
        for ((r, m), s) in self.input.iter_mut().zip(mult).zip(shift) {
            *r = checked_requant(m, s)?;
        }
        decode_dense(&mut blobs, &mut self.l1)?;
        decode_dense(&mut blobs, &mut self.l2)?;
        decode_dense(&mut blobs, &mut self.l3)?;
        let mut scale = [0i32; 1];
        blobs.read_i32(&mut scale)?;
        blobs.finish()?;
        if !(0..=1 << 16).contains(&scale[0]) {
            return Err(Error::BadWeights);
        }
        self.action_scale_mm = scale[0];
        Ok(header)
    }
}

fn checked_requant(m: i32, s: i8) -> Result<Requant, Error> {
    if m < 0 || !(1..=62).contains(&s) {
        return Err(Error::BadWeights);
    }
    Ok(Requant { multiplier: m, shift: s as u8 })
}

fn encode_dense<const I: usize, const O: usize>(w: &mut model::Writer<'_>, d: &QDense<I, O>) {
    w.blob_i8(d.weight.as_flattened());
    w.blob_i32(&d.bias);
    w.blob_i32(&d.requant.map(|r| r.multiplier));
    w.blob_i8(&d.requant.map(|r| r.shift as i8));
}

fn decode_dense<const I: usize, const O: usize>(b: &mut model::Blobs<'_>, d: &mut QDense<I, O>) -> Result<(), Error> {
    b.read_i8(d.weight.as_flattened_mut())?;
    b.read_i32(&mut d.bias)?;
    if d.bias.iter().any(|v| !(-infer::BIAS_MAX..=infer::BIAS_MAX).contains(v)) {
        return Err(Error::BadWeights);
    }
    let mut mult = [0i32; O];
    let mut shift = [0i8; O];
    b.read_i32(&mut mult)?;
    b.read_i8(&mut shift)?;
    for ((r, m), s) in d.requant.iter_mut().zip(mult).zip(shift) {
        *r = checked_requant(m, s)?;
    }
    Ok(())
}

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
/// A channel without an accepted reading is estimated (see [`Controller::step`]) for at most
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
}

/// Running counts of sensor faults, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultCounts {
    /// Channel readings held at their last valid value.
    pub held: u64,
    /// Channel readings saturated into range.
    pub saturated: u64,
    /// Channel readings rejected as implausible.
    pub implausible: u64,
    /// Steps answered with the safe action.
    pub safe_actions: u64,
}

/// The firmware controller: sensor guard, quantised policy, output saturation.
#[derive(Debug, Clone)]
pub struct Controller<'p, const H1: usize, const H2: usize> {
    policy: &'p QMlp<3, H1, H2, 1>,
    last: [i32; 3],
    stale: [u8; 3],
    seen: [bool; 3],
    prev_raw: [i32; 3],
    raw_ok: [bool; 3],
    rejected: [u8; 3],
    a_prev: i32,
    /// Fault counts since start.
    pub faults: FaultCounts,
}

impl<'p, const H1: usize, const H2: usize> Controller<'p, H1, H2> {
    /// A controller over a decoded policy.
    pub fn new(policy: &'p QMlp<3, H1, H2, 1>) -> Self {
        Controller {
            policy,
            last: [0; 3],
            stale: [0; 3],
            seen: [false; 3],
            prev_raw: [0; 3],
            raw_ok: [false; 3],
            rejected: [0; 3],
            a_prev: 0,
            faults: FaultCounts::default(),
        }
    }

    /// One control step: the commanded acceleration (mm/s², within ±2000) and what the guard did.
    /// Never panics, for any frame.
    ///
    /// Each reading flagged valid is saturated into range (a speed below
    /// −[`MAX_NEGATIVE_SPEED_MM`] is implausible instead), then checked against kinematics
    /// (analytical redundancy: in this plant any one channel follows from the other two and the
    /// last command):
    ///
    /// 1. ego speed against `v_prev + a_prev` (±[`MAX_EGO_SPEED_SURPRISE_MM`]);
    /// 2. lead speed against its previous value (±[`MAX_LEAD_SPEED_STEP_MM`]);
    /// 3. gap against `d_prev + v_lead − v` (±[`MAX_GAP_SURPRISE_MM`]), with the lead reading if it
    ///    passed 2, so that a gap/speed inconsistency is blamed on the gap; without a lead reading
    ///    the lead may have changed speed, and the bound widens by [`MAX_LEAD_SPEED_STEP_MM`].
    ///
    /// Two rules catch stuck sensors, whose readings stay plausible: a reading equal to its
    /// predecessor while its estimate moved by more than [`STUCK_MARGIN`] is implausible, and a lead
    /// reading equal to its predecessor while the gap moves as only a changed lead speed explains
    /// is blamed (not the gap).
    ///
    /// A channel that is invalid or implausible is estimated: `v = max(0, v_prev + a_prev)`,
    /// `v_lead = v + (d − d_prev)` when the gap is good (else its previous value),
    /// `d = d_prev + v_lead − v` (and, before any ego reading, `v = v_lead − (d − d_prev)`). An
    /// estimate made from accepted readings of the other channels is exact in this plant and does
    /// not age; one made from estimates ages. An exact estimate is never overruled; a channel whose
    /// estimate has aged and that was rejected for [`RECKON_STEPS`] steps in a row is re-acquired
    /// when two successive readings agree with each other by the same rules (the estimate may have
    /// drifted). After [`RECKON_STEPS`] steps of aged estimates, the answer is the fallback of
    /// [`SAFE_ACTION_MM`], flagged `safe_action`. A stuck reading within [`STUCK_MARGIN`] of the
    /// truth, or a slow drift within the bounds, is not detected.
    pub fn step(&mut self, f: &SensorFrame) -> (i32, GuardReport) {
        let mut rep = GuardReport::default();
        let raw = [f.v, f.v_lead, f.d];
        let hi = [SPEED_MAX_MM, SPEED_MAX_MM, GAP_MAX_MM];
        let mut x = [0i32; 3];
        let mut ok = [false; 3];
        for c in 0..3 {
            if f.valid[c] {
                x[c] = raw[c].max(0).min(hi[c]); // not `clamp`: its `min <= max` assert is a panic path
                rep.saturated += u8::from(x[c] != raw[c]);
                // No speed in this plant is negative: beyond sensor noise, such a reading is a fault.
                ok[c] = c == 2 || raw[c] >= -MAX_NEGATIVE_SPEED_MM;
                rep.implausible += u8::from(!ok[c]);
            } else {
                rep.held += 1;
            }
        }
        // A reading repeated to the unit while its estimate moved on is a stuck sensor, however
        // close it still is.
        let frozen = |c: usize| self.raw_ok[c] && x[c] == self.prev_raw[c];
        // Whether an accepted reading is implausible: it fails against its estimate (or is stuck),
        // unless it is re-acquired against its own previous reading.
        let implausible = |c: usize, against_estimate: i32, against_previous: i32, limit: i32| {
            let fine = |err: i32| err.saturating_abs() <= limit;
            let stuck = frozen(c) && against_estimate.saturating_abs() > STUCK_MARGIN;
            // Only an aged estimate may have drifted: an exact one is never overruled.
            let reacquired = self.stale[c] > 0
                && self.rejected[c] >= RECKON_STEPS
                && self.raw_ok[c]
                && fine(against_previous)
                && !stuck;
            self.seen[c] && (!fine(against_estimate) || stuck) && !reacquired
        };
        let mut reject = |c: usize, ok: &mut [bool; 3]| {
            ok[c] = false;
            rep.implausible += 1;
        };
        let v_pred = self.last[0].saturating_add(self.a_prev).max(0);
        let ego_previous = x[0] - self.prev_raw[0].saturating_add(self.a_prev).max(0);
        if ok[0] && implausible(0, x[0] - v_pred, ego_previous, MAX_EGO_SPEED_SURPRISE_MM) {
            reject(0, &mut ok);
        }
        if ok[1] && implausible(1, x[1] - self.last[1], x[1] - self.prev_raw[1], MAX_LEAD_SPEED_STEP_MM) {
            reject(1, &mut ok);
        }
        // Before any ego reading, the other two channels give it: v = v_lead − (d − d_prev).
        let gap_step = |ok: &[bool; 3]| (ok[2] && self.seen[2]).then(|| x[2].saturating_sub(self.last[2]));
        let v = if ok[0] {
            x[0]
        } else if !self.seen[0] && ok[1] && gap_step(&ok).is_some() {
            x[1].saturating_sub(gap_step(&ok).unwrap_or(0)).clamp(0, SPEED_MAX_MM)
        } else {
            v_pred
        };
        // The gap one step on from `from`, if the lead drove at `lead`.
        let gap_after = |from: i32, lead: i32| from.saturating_add(lead.saturating_sub(v));
        // A lead reading frozen at its previous value while the gap moves in a way that only a
        // changed lead speed explains (within that change's bound) is a stuck lead sensor: blame
        // the lead, not the gap, so that the gap reconstructs it.
        if ok[1] && ok[2] && self.seen[1] && self.seen[2] && frozen(1) && !frozen(2) {
            let err = x[2].saturating_sub(gap_after(self.last[2], x[1])).saturating_abs();
            if err > MAX_GAP_SURPRISE_MM && err <= MAX_GAP_SURPRISE_MM + MAX_LEAD_SPEED_STEP_MM {
                reject(1, &mut ok);
            }
        }
        let lead_guess = if ok[1] { x[1] } else { self.last[1] };
        let d_pred = gap_after(self.last[2], lead_guess);
        let d_self = gap_after(self.prev_raw[2], lead_guess);
        // Without a lead reading, the lead may have changed speed by up to MAX_LEAD_SPEED_STEP_MM
        // since the value `d_pred` uses: a gap that moved by that much more is still plausible
        // (and is what reconstructs the lead speed below).
        let gap_limit = if ok[1] { MAX_GAP_SURPRISE_MM } else { MAX_GAP_SURPRISE_MM + MAX_LEAD_SPEED_STEP_MM };
        if ok[2] && implausible(2, x[2].saturating_sub(d_pred), x[2].saturating_sub(d_self), gap_limit) {
            reject(2, &mut ok);
        }
        let lead = match (ok[1], gap_step(&ok)) {
            (true, _) => x[1],
            (false, Some(step)) => v.saturating_add(step).clamp(0, SPEED_MAX_MM),
            (false, None) => self.last[1],
        };
        let d = if ok[2] { x[2] } else { gap_after(self.last[2], lead).clamp(0, GAP_MAX_MM) };
        let est = [v, lead, d];
        // An estimate is exact (in this plant) when the channels it comes from were accepted, so
        // it does not age: the ego speed from our own command (or from lead and gap), the lead
        // speed from ego and gap, the gap from both speeds.
        let supported =
            [self.seen[0] || (ok[1] && ok[2] && self.seen[2]), ok[0] && ok[2] && self.seen[2], ok[0] && ok[1]];
        for c in 0..3 {
            self.rejected[c] = if ok[c] { 0 } else { self.rejected[c].saturating_add(1) };
            if ok[c] {
                self.stale[c] = 0;
                self.seen[c] = true;
            } else if supported[c] && (self.seen[c] || c == 0) {
                self.seen[c] = true;
            } else {
                self.stale[c] = self.stale[c].saturating_add(1);
            }
            if self.seen[c] {
                self.last[c] = est[c];
            }
            self.raw_ok[c] = f.valid[c];
            self.prev_raw[c] = x[c];
        }
        self.faults.held += rep.held as u64;
        self.faults.saturated += rep.saturated as u64;
        self.faults.implausible += rep.implausible as u64;
        let fresh = |c: usize| self.seen[c] && self.stale[c] <= RECKON_STEPS;
        let a = if fresh(0) && fresh(1) && fresh(2) {
            self.policy.forward(&self.last)[0]
        } else {
            rep.safe_action = true;
            self.faults.safe_actions += 1;
            if fresh(0) && fresh(1) { ((self.last[1] - self.last[0]) / 2).clamp(-2000, 0) } else { SAFE_ACTION_MM }
        };
        let a_max = (A_MAX as i32) * 1000;
        let a = a.clamp(-a_max, a_max);
        self.a_prev = a;
        (a, rep)
    }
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

/// FNV-1a (64-bit) over the exact bytes of a closed-loop trace: per step the action (`i32` LE)
/// and the plant's `v` and `d` (`f32` bits, LE). The same on host and target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TraceHash(pub u64);

impl Default for TraceHash {
    fn default() -> Self {
        TraceHash(0xcbf2_9ce4_8422_2325)
    }
}

impl TraceHash {
    /// Feeds bytes.
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Feeds one step.
    pub fn step(&mut self, action_mm: i32, v: f32, d: f32) {
        self.update(&action_mm.to_le_bytes());
        self.update(&v.to_bits().to_le_bytes());
        self.update(&d.to_bits().to_le_bytes());
    }
}

/// What a closed-loop run of the firmware controller produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSummary {
    /// The trace hash over every step.
    pub hash: TraceHash,
    /// Metrics of the four segments.
    pub metrics: crate::metrics::SegmentedMetrics,
    /// Sensor faults the guard handled.
    pub faults: FaultCounts,
    /// Steps run.
    pub steps: usize,
}

/// Runs the firmware controller in closed loop with the f32 plant over `lead` (segments of the
/// given lengths). `sensor` may alter each observation before it is converted to a frame (fault
/// injection; the identity for a clean run). `on_step` sees each step's record and action.
pub fn closed_loop<const H1: usize, const H2: usize>(
    policy: &QMlp<3, H1, H2, 1>,
    lead: &[f32],
    lengths: [usize; 3],
    mut sensor: impl FnMut(usize, Observation) -> Observation,
    mut on_step: impl FnMut(&crate::dynamics::StepRecord, i32),
) -> Result<LoopSummary, Error> {
    let (mut env, mut obs) = crate::dynamics::Env::reset(lead)?;
    let mut ctl = Controller::new(policy);
    let mut metrics = crate::metrics::SegmentedMetrics::with_lengths(lengths);
    let mut hash = TraceHash::default();
    let mut k = 0;
    loop {
        let (a_mm, _) = ctl.step(&frame_of(&sensor(k, obs)));
        let step = env.step(a_mm as f32 / 1000.0)?;
        hash.step(a_mm, step.record.v, step.record.d);
        metrics.push(step.record);
        on_step(&step.record, a_mm);
        obs = step.observation;
        k += 1;
        if step.truncated {
            break;
        }
    }
    Ok(LoopSummary { hash, metrics, faults: ctl.faults, steps: k })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::TestSequence;

    /// A deterministic pseudo-random policy with trained-like magnitudes.
    /// The quantised twin of a float policy, calibrated on its own ranges.
    fn quantized(m: &Mlp<3, 16, 16, 1>) -> QMlp<3, 16, 16, 1> {
        let mut q = QMlp::zeroed();
        quantize(m, &calibrated(m), &mut q).unwrap();
        q
    }

    fn toy_policy() -> Mlp<3, 16, 16, 1> {
        let mut m = Mlp::<3, 16, 16, 1>::zeroed(2.0);
        let mut s = 0x1234_5678u32;
        let mut r = |scale: f32| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32 - 0.5) * 2.0 * scale
        };
        m.l1.weight.iter_mut().flatten().for_each(|w| *w = r(0.5));
        m.l1.bias.iter_mut().for_each(|w| *w = r(0.5));
        m.l2.weight.iter_mut().flatten().for_each(|w| *w = r(0.25));
        m.l2.bias.iter_mut().for_each(|w| *w = r(0.1));
        m.l3.weight.iter_mut().flatten().for_each(|w| *w = r(0.25));
        m.l3.bias = [0.05];
        m
    }

    fn calibrated(m: &Mlp<3, 16, 16, 1>) -> Calibration<3> {
        let mut cal = Calibration::default();
        for v in 0..30 {
            for d in 0..40 {
                cal.observe(m, &[v as f32, 10.0, d as f32]);
            }
        }
        cal
    }

    #[test]
    fn integer_tanh_error_bound_over_every_input() {
        let mut worst: f64 = 0.0;
        for x in -(9 << 12)..=(9 << 12) {
            let exact = libm::tanh(x as f64 / 4096.0);
            let got = tanh_q15(x) as f64 / 32768.0;
            worst = worst.max((got - exact).abs());
        }
        assert!(worst < 3e-4, "worst error {worst}");
        assert_eq!(tanh_q15(0), 0);
        assert_eq!(tanh_q15(i32::MAX), 32767);
        assert_eq!(tanh_q15(i32::MIN), -32767);
    }

    #[test]
    fn tanh_table_is_what_libm_gives() {
        for (k, &v) in infer::TANH_Q15.iter().enumerate() {
            let exact = libm::round(libm::tanh(k as f64 / 32.0) * 32768.0).min(32767.0);
            assert_eq!(v as f64, exact, "entry {k}");
        }
    }

    #[test]
    fn requant_rounds_half_up_and_matches_the_real_factor() {
        let r = requant_of(0.5).unwrap();
        assert_eq!((r.multiplier, r.shift), (1 << 30, 31));
        assert_eq!(r.apply(3), 2); // 1.5 -> 2
        assert_eq!(r.apply(-3), -1); // -1.5 -> -1 (half toward +inf)
        assert_eq!(r.apply(5), 3);
        for f in [1e-6, 0.0123, 0.7, 1.0, 3.3, 1234.5] {
            let q = requant_of(f).unwrap();
            let got = q.apply(1_000_000) as f64;
            assert!((got - f * 1e6).abs() <= 0.5 + 1e-6 * f * 1e6, "{f}: {got}");
        }
        assert_eq!(requant_of(f64::NAN), Err(Error::BadWeights));
        assert_eq!(requant_of(-1.0), Err(Error::BadWeights));
        // extreme inputs never overflow
        let q = requant_of(0.999).unwrap();
        assert!(q.apply(i32::MAX) > 0 && q.apply(i32::MIN) < 0);
    }

    #[test]
    fn quantised_policy_tracks_the_float_policy() {
        let m = toy_policy();
        let q = quantized(&m);
        let mut worst: f32 = 0.0;
        for v in 0..25 {
            for d in 0..35 {
                let obs = [v as f32 * 1.1, 9.5, d as f32 * 1.07];
                let f = m.forward(&obs)[0];
                let i = q.forward(&[(obs[0] * 1000.0) as i32, (obs[1] * 1000.0) as i32, (obs[2] * 1000.0) as i32])[0];
                worst = worst.max((f - i as f32 / 1000.0).abs());
            }
        }
        assert!(worst < 0.05, "largest action difference {worst} m/s²");
    }

    #[test]
    fn q8_model_file_round_trip_and_kind_checks() {
        let m = toy_policy();
        let q = quantized(&m);
        let meta = Metadata { schedule: "test", seed: 1, profile_seed: 2, steps: 3, config: "" };
        let bytes = q.to_model_bytes(&meta).unwrap();
        let mut back = QMlp::zeroed();
        let header = back.decode_into(&bytes).unwrap();
        assert_eq!(back, q);
        assert_eq!(header.metadata, meta);
        // a quantised file is refused by the float reader, and the other way round
        let mut f = Mlp::<3, 16, 16, 1>::zeroed(0.0);
        assert_eq!(
            f.decode_into(&bytes),
            Err(Error::WrongNumberFormat { found: NumberFormat::Q8, expected: NumberFormat::F32 })
        );
        let fbytes = m.to_model_bytes(&meta).unwrap();
        assert!(matches!(back.decode_into(&fbytes), Err(Error::WrongNumberFormat { .. })));
        let mut other = QMlp::<3, 8, 8, 1>::zeroed();
        assert!(matches!(other.decode_into(&bytes), Err(Error::ShapeMismatch { .. })));
    }

    #[test]
    fn the_integer_path_has_no_float_type() {
        let src = include_str!("infer.rs");
        for (n, line) in src.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            assert!(!code.contains("f32") && !code.contains("f64"), "float type on line {}: {line}", n + 1);
        }
    }

    #[test]
    fn guard_holds_saturates_and_falls_back_to_the_safe_action() {
        let q = quantized(&toy_policy());
        let mut c = Controller::new(&q);
        // no valid reading yet: safe action
        let (a, rep) = c.step(&SensorFrame { valid: [false; 3], ..Default::default() });
        assert_eq!((a, rep.safe_action), (SAFE_ACTION_MM, true));
        let good = SensorFrame { v: 10_000, v_lead: 10_000, d: 17_500, valid: [true; 3] };
        let (a_good, rep) = c.step(&good);
        assert!(!rep.safe_action && a_good.abs() <= 2000);
        // a dropped gap with both speeds good is dead-reckoned exactly, indefinitely
        let lost_gap = SensorFrame { valid: [true, true, false], d: i32::MIN, ..good };
        for _ in 0..2 * RECKON_STEPS {
            let (_, rep) = c.step(&SensorFrame { v: c.last[0] + c.a_prev, v_lead: c.last[0] + c.a_prev, ..lost_gap });
            assert_eq!((rep.held, rep.safe_action), (1, false));
        }
        // gap and lead speed both lost: the estimates age, and within RECKON_STEPS + 1 steps a fallback
        let lost_two = SensorFrame { valid: [true, false, false], ..lost_gap };
        let first_fallback = (1..=RECKON_STEPS as usize + 1)
            .find(|_| c.step(&SensorFrame { v: c.last[0] + c.a_prev, ..lost_two }).1.safe_action);
        assert!(first_fallback.is_some_and(|k| k > RECKON_STEPS as usize / 2), "{first_fallback:?}");
        assert_eq!(c.faults.safe_actions, 2);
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
        let mut c = Controller::new(&q);
        let good = SensorFrame { v: 10_000, v_lead: 10_000, d: 17_500, valid: [true; 3] };
        let (a_good, _) = c.step(&good);
        // the plant integrates the command: the next ego speed is v + a
        let v1 = 10_000 + a_good;
        let d1 = 17_500 + (10_000 - v1);
        // a gap spike of +80 m is not what d + v_lead - v predicts: rejected and dead-reckoned
        let (_, rep) = c.step(&SensorFrame { v: v1, d: d1 + 80_000, ..good });
        assert_eq!((rep.implausible, rep.safe_action, c.last[2]), (1, false, d1));
        // a lost lead speed is recovered exactly from the gap's change
        let v2 = v1 + c.a_prev;
        let d2 = d1 + (11_000 - v2);
        let (_, rep) = c.step(&SensorFrame { v: v2, v_lead: 0, d: d2, valid: [true, false, true] });
        assert_eq!((rep.held, c.last[1]), (1, 11_000));
        // an ego-speed reading 5 m/s off v + a is rejected, and v + a used instead
        let v3 = v2 + c.a_prev;
        let (_, rep) = c.step(&SensorFrame { v: v3 + 5_000, v_lead: 11_000, d: d2 + 11_000 - v3, ..good });
        assert_eq!((rep.implausible, c.last[0]), (1, v3));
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
        let mut c = Controller::new(&q);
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
            assert_eq!(c.last, [plant.v, lead, plant.d], "step {k}: {frame:?}");
            let expected = match rejected {
                2 => u8::from(moved), // a frozen ego reading is only wrong when the ego moved
                r => r,
            };
            assert_eq!((rep.implausible, rep.safe_action), (expected, false), "step {k}: {frame:?}");
        }
        // a little below zero is standstill noise and saturates; further below is a fault
        let mut c = Controller::new(&q);
        let (_, rep) = c.step(&SensorFrame { v: -300, v_lead: -9_000, d: 17_500, valid: [true; 3] });
        assert_eq!((rep.saturated, rep.implausible), (2, 1));
    }

    #[test]
    fn nan_and_infinite_readings_become_invalid_channels() {
        let f = frame_of(&[f32::NAN, f32::INFINITY, 12.3456]);
        assert_eq!(f.valid, [false, false, true]);
        assert_eq!(f.d, 12_346);
        assert_eq!(to_milli(-0.0005), Some(-1));
        assert_eq!(to_milli(1e30), Some(i32::MAX));
    }

    #[test]
    fn closed_loop_is_deterministic() {
        let q = quantized(&toy_policy());
        let t = TestSequence::generate(0);
        let a = closed_loop(&q, t.as_slice(), [1200; 3], |_, o| o, |_, _| {}).unwrap();
        let b = closed_loop(&q, t.as_slice(), [1200; 3], |_, o| o, |_, _| {}).unwrap();
        assert_eq!(a.hash, b.hash);
        assert_eq!(a.steps, 3600);
    }
}
