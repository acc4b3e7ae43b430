//! Everything a closed-loop run meets besides its controller (docs/SEMANTICS.md §13): the lead's
//! speeds, the [cuts](crate::cut) that change the vehicle ahead, and the [error](ReadingError)
//! of each reading; and the scene CSV, from which a target's test image is built.
//!
//! Before step `k`'s command a cut at `k` sets the gap and the reading shows the new vehicle's
//! speed `lead[k]`; then the reading gets step `k`'s errors. The plant moves with the true values.

use core::fmt;

use crate::{
    cut::{Cut, CutGap},
    dynamics::{Env, Observation},
    reading_noise::ReadingError,
};

/// The lead's speeds with the cuts and the reading errors of one run, borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene<'a> {
    /// The speed of the vehicle ahead during each step (m/s), one sample per step.
    pub lead: &'a [f32],
    /// The changes of the vehicle ahead, at most one per step.
    pub cuts: &'a [Cut],
    /// The errors of step `k`'s reading at `errors[k]`; a step without one is read exactly (an
    /// empty slice: a noise-free radar).
    pub errors: &'a [ReadingError],
}

impl<'a> Scene<'a> {
    /// The lead's speeds alone: no cut, exact readings.
    pub const fn lead(lead: &'a [f32]) -> Self {
        Scene { lead, cuts: &[], errors: &[] }
    }

    /// Before step `k`'s command: the cut at `k`, if there is one, applied to `env`, whose true
    /// observation is `obs`. Returns the observation after it (the new vehicle's speed
    /// `lead[k]`, the new gap), or `None` when nothing changes at `k`.
    pub fn apply_cut(&self, k: usize, env: &mut Env<'_>, obs: Observation) -> Option<Observation> {
        let cut = self.cuts.iter().find(|c| c.step == k)?;
        let gap = cut.gap.resolve(obs[2]);
        env.set_gap(gap);
        Some([obs[0], self.lead.get(k).copied().unwrap_or(obs[1]), gap])
    }

    /// What step `k` reads of the true observation `obs`: its errors applied, if it has any.
    pub fn reading(&self, k: usize, obs: Observation) -> Observation {
        self.errors.get(k).map_or(obs, |e| e.apply(obs))
    }
}

/// The header of a scene CSV with cuts or reading errors. One line per step: the lead's speed
/// (m/s); the cut before the step's command, empty for none, a gap `G` (m: a vehicle cutting in
/// at `G`) or `+X` (m: the lead leaving, the next vehicle `X` beyond it); the reading's two
/// errors (m/s, m), both empty on every line for exact readings.
pub const CSV_HEADER: &str = "speed,cut,lead_speed_error,gap_error";

/// Writes `scene` as a scene CSV. A scene of the lead alone is written as a profile CSV (the
/// header `speed`), which every profile reader takes. `f32`'s `Display` is the shortest text
/// that parses back to the same bits, so `SceneBuf::parse_csv` (feature `alloc`) reads exactly
/// what was written.
pub fn write_csv<W: fmt::Write>(w: &mut W, scene: &Scene<'_>) -> fmt::Result {
    if scene.cuts.is_empty() && scene.errors.is_empty() {
        return crate::profile::write_csv(w, scene.lead);
    }
    writeln!(w, "{CSV_HEADER}")?;
    for (k, v) in scene.lead.iter().enumerate() {
        write!(w, "{v},")?;
        match scene.cuts.iter().find(|c| c.step == k).map(|c| c.gap) {
            Some(CutGap::At(g)) => write!(w, "{g}")?,
            Some(CutGap::Beyond(x)) => write!(w, "+{x}")?,
            None => {}
        }
        match scene.errors.get(k) {
            Some(e) => writeln!(w, ",{},{}", e.lead_speed, e.gap)?,
            None => writeln!(w, ",,")?,
        }
    }
    Ok(())
}

/// A scene that owns its data: what a scene CSV holds.
#[cfg(feature = "alloc")]
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneBuf {
    /// The lead's speeds (m/s).
    pub lead: alloc::vec::Vec<f32>,
    /// The cuts, in step order.
    pub cuts: alloc::vec::Vec<Cut>,
    /// One reading error per step, or none.
    pub errors: alloc::vec::Vec<ReadingError>,
}

#[cfg(feature = "alloc")]
impl SceneBuf {
    /// The scene, borrowed.
    pub fn scene(&self) -> Scene<'_> {
        Scene { lead: &self.lead, cuts: &self.cuts, errors: &self.errors }
    }

    /// Parses a scene CSV ([`CSV_HEADER`]), or a profile CSV (the header `speed`: the lead
    /// alone). Blank lines and a trailing `\r` are ignored.
    ///
    /// # Errors
    ///
    /// [`Error::Csv`](crate::Error::Csv), naming the 1-based line: another header, another
    /// number of fields than the header's, a speed that is not a finite number `≥ 0`, a
    /// malformed cut, a reading error that is not a finite number (or only one of the two),
    /// errors on some steps only, no samples.
    pub fn parse_csv(text: &str) -> Result<Self, crate::Error> {
        use crate::CsvErrorKind as Kind;
        let csv = |line, kind| crate::Error::Csv { line, kind };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
        let fields = match lines.next() {
            Some((_, crate::profile::CSV_HEADER)) => 1,
            Some((_, CSV_HEADER)) => 4,
            _ => return Err(csv(1, Kind::MissingSceneHeader)),
        };
        let mut buf = SceneBuf::default();
        let mut last_line = 1;
        for (line, text) in lines {
            last_line = line;
            if text.is_empty() {
                continue;
            }
            let mut row = [""; 4];
            let mut found = 0;
            for field in text.split(',') {
                if let Some(slot) = row.get_mut(found) {
                    *slot = field.trim();
                }
                found += 1;
            }
            if found != fields {
                return Err(csv(line, Kind::FieldCount { found, expected: fields }));
            }
            let k = buf.lead.len();
            let speed: f32 = row[0].parse().map_err(|_| csv(line, Kind::NotANumber))?;
            if !speed.is_finite() {
                return Err(csv(line, Kind::NonFinite));
            }
            if speed < 0.0 {
                return Err(csv(line, Kind::Negative));
            }
            buf.lead.push(speed);
            if let Some(gap) = parse_cut(row[1]).ok_or(csv(line, Kind::BadCut))? {
                buf.cuts.push(Cut { step: k, gap });
            }
            match parse_error(row[2], row[3]).ok_or(csv(line, Kind::BadReadingError))? {
                Some(e) if buf.errors.len() == k => buf.errors.push(e),
                None if buf.errors.is_empty() => {}
                _ => return Err(csv(line, Kind::ReadingErrorsOnSomeSteps)),
            }
        }
        if buf.lead.is_empty() {
            return Err(csv(last_line, Kind::NoSamples));
        }
        Ok(buf)
    }
}

/// A cut field: `Some(None)` when empty, `None` when malformed.
#[cfg(feature = "alloc")]
fn parse_cut(field: &str) -> Option<Option<CutGap>> {
    if field.is_empty() {
        return Some(None);
    }
    let gap = match field.strip_prefix('+') {
        Some(x) => CutGap::Beyond(x.parse::<f32>().ok().filter(|x| x.is_finite() && *x >= 0.0)?),
        None => CutGap::At(field.parse::<f32>().ok().filter(|g| g.is_finite() && *g > 0.0)?),
    };
    Some(Some(gap))
}

/// The two error fields: `Some(None)` when both are empty, `None` when malformed.
#[cfg(feature = "alloc")]
fn parse_error(lead_speed: &str, gap: &str) -> Option<Option<ReadingError>> {
    let finite = |s: &str| s.parse::<f32>().ok().filter(|x| x.is_finite());
    match (lead_speed.is_empty(), gap.is_empty()) {
        (true, true) => Some(None),
        (false, false) => Some(Some(ReadingError { lead_speed: finite(lead_speed)?, gap: finite(gap)? })),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CsvErrorKind, Error, reading_noise::ReadingNoise};

    fn example() -> SceneBuf {
        let lead: Vec<f32> = (0..8).map(|k| 20.0 - k as f32 * 0.7).collect();
        let mut s = ReadingNoise::radar(3).sampler();
        SceneBuf {
            errors: (0..lead.len()).map(|_| s.next_error()).collect(),
            lead,
            cuts: vec![Cut { step: 2, gap: CutGap::At(6.5) }, Cut { step: 5, gap: CutGap::Beyond(30.25) }],
        }
    }

    #[test]
    fn a_scene_reads_back_bit_for_bit() {
        for scene in [example(), SceneBuf { errors: vec![], ..example() }, SceneBuf { cuts: vec![], ..example() }] {
            let mut text = String::new();
            write_csv(&mut text, &scene.scene()).unwrap();
            assert!(text.starts_with(CSV_HEADER));
            assert_eq!(SceneBuf::parse_csv(&text).unwrap(), scene);
        }
    }

    #[test]
    fn the_lead_alone_is_written_as_a_profile_csv_and_read_back_as_a_scene() {
        let lead: Vec<f32> = (0..150).map(|k| 10.0 + (k % 7) as f32 * 0.3).collect();
        let mut text = String::new();
        write_csv(&mut text, &Scene::lead(&lead)).unwrap();
        let mut profile = [0.0; 150];
        assert_eq!(crate::profile::parse_csv(&text, &mut profile), Ok(150));
        assert_eq!(profile.as_slice(), lead.as_slice());
        assert_eq!(SceneBuf::parse_csv(&text).unwrap(), SceneBuf { lead, ..SceneBuf::default() });
    }

    #[test]
    fn malformed_scenes_name_their_line_and_fault() {
        let bad = |body: &str| match SceneBuf::parse_csv(&format!("{CSV_HEADER}\n20,,0.1,0.2\n{body}\n")) {
            Err(Error::Csv { line, kind }) => (line, kind),
            other => panic!("{body:?}: {other:?}"),
        };
        assert_eq!(bad("20,,0.1"), (3, CsvErrorKind::FieldCount { found: 3, expected: 4 }));
        assert_eq!(bad("x,,0.1,0.2"), (3, CsvErrorKind::NotANumber));
        assert_eq!(bad("-1,,0.1,0.2"), (3, CsvErrorKind::Negative));
        assert_eq!(bad("inf,,0.1,0.2"), (3, CsvErrorKind::NonFinite));
        for cut in ["0", "-3", "+-1", "+", "near", "NaN", "+inf"] {
            assert_eq!(bad(&format!("20,{cut},0.1,0.2")), (3, CsvErrorKind::BadCut), "{cut}");
        }
        assert_eq!(bad("20,,0.1,"), (3, CsvErrorKind::BadReadingError));
        assert_eq!(bad("20,,NaN,0.2"), (3, CsvErrorKind::BadReadingError));
        assert_eq!(bad("20,,,"), (3, CsvErrorKind::ReadingErrorsOnSomeSteps));
        let later = SceneBuf::parse_csv(&format!("{CSV_HEADER}\n20,,,\n20,,0.1,0.2\n"));
        assert_eq!(later, Err(Error::Csv { line: 3, kind: CsvErrorKind::ReadingErrorsOnSomeSteps }));
        assert_eq!(
            SceneBuf::parse_csv("time,speed\n1,2\n"),
            Err(Error::Csv { line: 1, kind: CsvErrorKind::MissingSceneHeader })
        );
        assert_eq!(
            SceneBuf::parse_csv(&format!("{CSV_HEADER}\n\n")),
            Err(Error::Csv { line: 2, kind: CsvErrorKind::NoSamples })
        );
    }

    #[test]
    fn a_cut_sets_the_gap_and_shows_the_new_vehicle_and_errors_touch_only_the_reading() {
        let buf = example();
        let scene = buf.scene();
        let (mut env, obs) = Env::reset(scene.lead).unwrap();
        assert_eq!(scene.apply_cut(0, &mut env, obs), None);
        env.step(0.0).unwrap();
        let before = env.step(0.0).unwrap().observation;
        let after = scene.apply_cut(2, &mut env, before).unwrap();
        assert_eq!(after, [before[0], scene.lead[2], 6.5]);
        assert_eq!(env.observation()[2], 6.5);
        assert_eq!(scene.reading(2, after), scene.errors[2].apply(after));
        assert_eq!(Scene::lead(scene.lead).reading(2, after), after);
    }
}
