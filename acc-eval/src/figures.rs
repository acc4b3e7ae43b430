//! Figures, as PNG and SVG: following distance with the safe zone, speeds, speed difference,
//! jerk, reward over training, the lead profiles; and combined panels across runs. Text uses
//! the embedded DejaVu Sans font, so no system font is needed.

use std::{path::Path, sync::Once};

use plotters::{coord::Shift, prelude::*};

use acc_host::{files, profiles::LevelProfiles, rollout::Rollout, training_log};

use crate::{Error, Result, stats};

/// The font family every figure registers and uses (DejaVu Sans, embedded).
pub const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (1100, 420);
/// The first five "tab10" colours of [`WIDE`].
const PALETTE: [RGBColor; 5] = [WIDE[1], WIDE[2], WIDE[3], WIDE[4], WIDE[5]];

/// Black, then matplotlib's ten "tab10" colours: for charts of more than five series
/// ([`Chart::wide_palette`]).
const WIDE: [RGBColor; 11] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Registers the embedded font under [`FONT`] (once), for drawings outside [`Chart`].
pub fn register_fonts() {
    fonts();
}

fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Draw each point as a dot instead of joining them with a line (a strip plot).
    pub dots: bool,
}

/// A line chart's content.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Horizontal reference lines `(y, label)`.
    pub hlines: Vec<(f64, String)>,
    /// Vertical markers (segment boundaries).
    pub vlines: Vec<f64>,
    /// The x range, when it is not the data's.
    pub x_range: Option<(f64, f64)>,
    /// Category names printed at x = 1, 2, ... in place of numbers (a strip plot); the axis then
    /// names the series, and the legend is left out.
    pub x_names: Vec<String>,
    /// Draw the series in black and the ten tab10 colours, series `i` in colour
    /// `i + palette_offset` (so that panels sharing their series keep each one's colour when one
    /// of them has an extra series first), instead of the five default colours.
    pub wide_palette: bool,
    /// See [`Chart::wide_palette`].
    pub palette_offset: usize,
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Figure { path: path.into(), message: e.to_string() }
}

fn bounds(c: &Chart) -> ((f64, f64), (f64, f64)) {
    let xs = c.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = c.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).chain(c.hlines.iter().map(|h| h.0));
    let (x0, x1) = range(xs);
    let (y0, y1) = range(ys.filter(|y| y.is_finite()));
    let pad = ((y1 - y0) * 0.05).max(1e-3);
    (c.x_range.unwrap_or((x0.min(x1), x1.max(x0 + 1.0))), (y0 - pad, y1 + pad))
}

fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Chart) -> std::result::Result<(), String> {
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let ((x0, x1), (y0, y1)) = bounds(c);
    let mut chart = ChartBuilder::on(area)
        .caption(&c.title, (FONT, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    // Category names sit at the integers; asking for labels four to a unit makes plotters place
    // its ticks at steps of 0.2 or 0.5, which include every integer.
    let name_at = |x: f64| {
        let i = x.round();
        if (x - i).abs() > 1e-6 || i < 1.0 {
            String::new()
        } else {
            c.x_names.get(i as usize - 1).cloned().unwrap_or_default()
        }
    };
    let x_label = |x: &f64| match x1 - x0 {
        _ if !c.x_names.is_empty() => name_at(*x),
        span if span >= 50.0 => format!("{x:.0}"),
        span if span >= 1.0 => format!("{x:.1}"),
        _ => format!("{x:.3}"),
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .x_label_formatter(&x_label)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235));
    // Other charts keep plotters' own label count.
    if !c.x_names.is_empty() {
        mesh.x_labels(4 * (c.x_names.len() + 1));
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for &x in &c.vlines {
        chart
            .draw_series(LineSeries::new([(x, y0), (x, y1)], BLACK.mix(0.35).stroke_width(1)))
            .map_err(|e| e.to_string())?;
    }
    for (y, label) in &c.hlines {
        let line = chart
            .draw_series(LineSeries::new([(x0, *y), (x1, *y)], RGBColor(200, 0, 0).mix(0.7).stroke_width(1)))
            .map_err(|e| e.to_string())?;
        if !label.is_empty() {
            line.label(label.clone()).legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RGBColor(200, 0, 0)));
        }
    }
    for (i, s) in c.series.iter().enumerate() {
        let color = if c.wide_palette { WIDE[(i + c.palette_offset) % WIDE.len()] } else { PALETTE[i % PALETTE.len()] };
        let drawn = if s.dots {
            chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.filled())))
        } else {
            chart.draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(1)))
        };
        drawn
            .map_err(|e| e.to_string())?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    if !c.x_names.is_empty() {
        return Ok(());
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// Writes `stem.png` and `stem.svg` with one chart.
pub fn write_chart(stem: &Path, c: &Chart) -> Result<()> {
    write_panels(stem, std::slice::from_ref(c))
}

/// Writes `stem.png` and `stem.svg` with charts stacked vertically (one panel per run).
pub fn write_panels(stem: &Path, charts: &[Chart]) -> Result<()> {
    fonts();
    let (w, h) = (SIZE.0, SIZE.1 * charts.len().max(1) as u32);
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let tmp_png = stem.with_extension("tmp.png");
    draw_stacked(BitMapBackend::new(&tmp_png, (w, h)).into_drawing_area(), charts).map_err(|e| plot_err(&png, e))?;
    std::fs::rename(&tmp_png, &png).map_err(files::io_err(&png))?;
    let mut text = String::new();
    draw_stacked(SVGBackend::with_string(&mut text, (w, h)).into_drawing_area(), charts)
        .map_err(|e| plot_err(&svg, e))?;
    Ok(files::write_atomic(&svg, text.as_bytes())?)
}

/// Writes `stem.png` alone, `charts` stacked vertically at `width` pixels, each panel `height`
/// high (the scenario figures, too many lines for an SVG worth its size).
pub fn write_png(stem: &Path, charts: &[Chart], (width, height): (u32, u32)) -> Result<()> {
    fonts();
    let png = stem.with_extension("png");
    let tmp_png = stem.with_extension("tmp.png");
    let h = height * charts.len().max(1) as u32;
    draw_stacked(BitMapBackend::new(&tmp_png, (width, h)).into_drawing_area(), charts)
        .map_err(|e| plot_err(&png, e))?;
    std::fs::rename(&tmp_png, &png).map_err(files::io_err(&png)).map_err(Error::from)
}

/// Draws `charts` stacked vertically on `root`, then presents it.
fn draw_stacked<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, charts: &[Chart]) -> std::result::Result<(), String> {
    for (area, c) in root.split_evenly((charts.len().max(1), 1)).iter().zip(charts) {
        draw(area, c)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Segment boundaries of a rollout (where the segment changes).
fn boundaries(r: &Rollout) -> Vec<f64> {
    r.segments.windows(2).enumerate().filter(|(_, w)| w[0] != w[1]).map(|(k, _)| (k + 1) as f64).collect()
}

fn series(label: &str, r: &Rollout, f: impl Fn(&acc_core::dynamics::StepRecord) -> f32) -> Series {
    Series {
        label: label.into(),
        points: r.records.iter().enumerate().map(|(k, rec)| (k as f64, f(rec) as f64)).collect(),
        dots: false,
    }
}

/// A figure this crate writes, by what it shows: the writers and the reports that link them name
/// it by this type, so a renamed figure cannot leave a dangling link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// The three lead profiles.
    Profiles,
    /// The performance profile across seeds (and its zoomed panel).
    PerformanceProfile,
    /// One dot per run and seed.
    SeedsStrip,
    /// One panel of a rollout ([`rollout_charts`]).
    Rollout(Panel),
    /// One panel per schedule of a rollout figure, as the paper's combined plots.
    Combined(Panel),
}

/// The per-rollout figures, in the order of [`rollout_charts`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panel {
    /// The gap, with the safe zone.
    Distance,
    /// Ego and lead speed.
    Speed,
    /// Ego speed less lead speed.
    SpeedDifference,
    /// The jerk.
    Jerk,
}

impl Panel {
    /// Every panel, in [`rollout_charts`]'s order.
    pub const ALL: [Panel; 4] = [Panel::Distance, Panel::Speed, Panel::SpeedDifference, Panel::Jerk];
}

impl Figure {
    /// The figure's file name without its extension (each is written as PNG and SVG).
    pub const fn stem(self) -> &'static str {
        use Panel::*;
        match self {
            Figure::Profiles => "profiles",
            Figure::PerformanceProfile => "performance_profile",
            Figure::SeedsStrip => "seeds_strip",
            Figure::Rollout(Distance) => "distance",
            Figure::Rollout(Speed) => "speed",
            Figure::Rollout(SpeedDifference) => "speed_difference",
            Figure::Rollout(Jerk) => "jerk",
            Figure::Combined(Distance) => "combined_distance",
            Figure::Combined(Speed) => "combined_speed",
            Figure::Combined(SpeedDifference) => "combined_speed_difference",
            Figure::Combined(Jerk) => "combined_jerk",
        }
    }
}

/// A metric a figure plots across runs, by what it is; [`Metric::label`] is its axis text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// The average reward per step over the whole test sequence.
    OverallAvgReward,
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

impl Metric {
    /// The metric's name on an axis.
    pub const fn label(self) -> &'static str {
        match self {
            Metric::OverallAvgReward => "overall avg. reward",
        }
    }
}

/// The per-rollout charts: distance, speeds, speed difference, jerk ([`Panel::ALL`]'s order).
pub fn rollout_charts(name: &str, r: &Rollout) -> [(Figure, Chart); 4] {
    let v = boundaries(r);
    let mk = |title: &str, y: &str, s: Vec<Series>, h: Vec<(f64, String)>| Chart {
        title: format!("{title} — {name}"),
        x_label: "time step (s); segments easy | medium | difficult".into(),
        y_label: y.into(),
        series: s,
        hlines: h,
        vlines: v.clone(),
        ..Chart::default()
    };
    let [distance, speed, speed_difference, jerk] = Panel::ALL.map(Figure::Rollout);
    [
        (
            distance,
            mk(
                "Following distance",
                "gap d (m)",
                vec![series("gap", r, |x| x.d)],
                vec![(5.0, "safe zone 5–30 m".into()), (30.0, String::new())],
            ),
        ),
        (speed, mk("Speed", "speed (m/s)", vec![series("lead", r, |x| x.v_lead), series("ego", r, |x| x.v)], vec![])),
        (
            speed_difference,
            mk(
                "Speed difference",
                "v_ego − v_lead (m/s)",
                vec![series("v_ego − v_lead", r, |x| x.v - x.v_lead)],
                vec![(0.0, "zero".into())],
            ),
        ),
        (jerk, mk("Jerk", "jerk (m/s³)", vec![series("jerk", r, |x| x.jerk)], vec![])),
    ]
}

/// Writes the per-rollout figures into `dir`.
pub fn write_rollout_figures(dir: &Path, name: &str, r: &Rollout) -> Result<()> {
    for (figure, chart) in rollout_charts(name, r) {
        write_chart(&dir.join(figure.stem()), &chart)?;
    }
    Ok(())
}

/// The figures of one evaluation in `dir`: the rollout charts and, when `training_log` exists,
/// the reward during training (rolling mean over 20 episodes).
pub fn write_eval_figures(dir: &Path, name: &str, r: &Rollout, training_log: Option<&Path>) -> Result<()> {
    write_rollout_figures(dir, name, r)?;
    if let Some(log) = training_log.filter(|p| p.exists()) {
        write_chart(&dir.join("training_reward"), &training_reward_chart(log, 20)?)?;
    }
    Ok(())
}

/// Reward over training from a run's `training_log.csv`: episode returns' rolling mean over
/// `window` episodes, against the global step.
pub fn training_reward_chart(log: &Path, window: usize) -> Result<Chart> {
    let pts: Vec<(f64, f64)> = training_log::read(log)?.iter().map(|r| (r.step as f64, r.mean_reward)).collect();
    let mut rolling = Vec::with_capacity(pts.len());
    let mut sum = 0.0;
    for i in 0..pts.len() {
        sum += pts[i].1;
        if i >= window {
            sum -= pts[i - window].1;
        }
        rolling.push((pts[i].0, sum / (i + 1).min(window) as f64));
    }
    // The first episodes (random actions, huge penalties) would flatten the axis: start the
    // chart where the rolling mean first exceeds -10 per step, if it ever does.
    let start = rolling.iter().position(|p| p.1 > -10.0).unwrap_or(0);
    Ok(Chart {
        title: format!("Mean step reward during training (rolling mean of {window} episodes)"),
        x_label: "training step".into(),
        y_label: "mean step reward".into(),
        series: vec![Series { label: "rolling mean".into(), points: rolling[start..].to_vec(), dots: false }],
        vlines: vec![33_333.0, 66_666.0],
        ..Chart::default()
    })
}

/// The three lead profiles.
pub fn profiles_chart(p: &LevelProfiles) -> Chart {
    Chart {
        title: format!("Lead-vehicle speed profiles ({})", p.source),
        x_label: "time step (s)".into(),
        y_label: "lead speed (m/s)".into(),
        series: acc_core::profile::Level::ALL
            .iter()
            .map(|&l| Series {
                label: l.name().into(),
                points: p.level(l).iter().enumerate().map(|(t, &v)| (t as f64, v as f64)).collect(),
                dots: false,
            })
            .collect(),
        ..Chart::default()
    }
}

/// A performance profile (rliable): for each schedule, the fraction of its runs whose score
/// exceeds each threshold `τ`, over the range of the scores and a quarter of it more on the right
/// (where every curve is 0, room for the legend). `groups` are `(schedule, scores)`.
pub fn performance_profile_chart(metric: Metric, groups: &[(String, Vec<f64>)]) -> Chart {
    let (lo, hi) = range(finite(groups));
    profile(format!("Performance profile: fraction of runs with {metric} > τ"), metric.label(), groups, lo, hi)
}

/// The same profile from Tukey's lower fence of all scores ([`stats::lower_fence`]) up, so that
/// the curves of the bulk of the runs can be told apart when a few outliers stretch the full
/// range; `None` when no score lies below the fence.
pub fn performance_profile_bulk_chart(metric: Metric, groups: &[(String, Vec<f64>)]) -> Option<Chart> {
    let all = finite(groups);
    let (lo, hi) = range(all.iter().copied());
    let fence = stats::lower_fence(&all);
    let below = all.iter().filter(|&&v| v < fence).count();
    (below > 0).then(|| {
        let kept = all.iter().copied().filter(|&v| v >= fence).fold(hi, f64::min);
        let title = format!(
            "Zoomed to the runs above the lower fence {fence:.3} (Q1 − 1.5 IQR of all {}); {below} lie below, down to {lo:.3}",
            all.len()
        );
        profile(title, metric.label(), groups, kept, hi)
    })
}

/// The finite scores of every group.
fn finite(groups: &[(String, Vec<f64>)]) -> Vec<f64> {
    groups.iter().flat_map(|g| g.1.iter().copied()).filter(|v| v.is_finite()).collect()
}

/// The smallest and the largest value (∞ and −∞ for none).
fn range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    values.into_iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}

/// The profile of `groups` over thresholds from just below `lo` to a quarter of the span past
/// `hi`.
fn profile(title: String, metric: &str, groups: &[(String, Vec<f64>)], lo: f64, hi: f64) -> Chart {
    let pad = ((hi - lo) * 0.05).max(1e-3);
    // A quarter of the span more on the right, where every curve is 0: room for the legend.
    let (t0, t1) = (lo - pad, hi + pad + 0.25 * (hi - lo));
    let taus: Vec<f64> = (0..=200).map(|i| t0 + (t1 - t0) * i as f64 / 200.0).collect();
    Chart {
        title,
        x_label: format!("threshold τ ({metric})"),
        y_label: "fraction of runs".into(),
        series: groups
            .iter()
            .map(|(name, v)| Series {
                label: format!("{name} ({} run{})", v.len(), if v.len() == 1 { "" } else { "s" }),
                points: taus
                    .iter()
                    .map(|&t| (t, v.iter().filter(|&&x| x > t).count() as f64 / v.len().max(1) as f64))
                    .collect(),
                dots: false,
            })
            .collect(),
        x_range: Some((taus[0], taus[taus.len() - 1])),
        ..Chart::default()
    }
}

/// A strip plot: one dot per run, schedules side by side at x = 1, 2, ..., named on the axis
/// (spread by seed within ±0.3 so equal scores stay visible; a single run at the centre).
/// `groups` are `(schedule, [(seed, score)])`.
pub fn strip_chart(metric: Metric, groups: &[(String, Vec<(u64, f64)>)]) -> Chart {
    Chart {
        title: format!("{metric} of each run (one dot per seed)"),
        x_label: "schedule".into(),
        y_label: metric.label().into(),
        series: groups
            .iter()
            .enumerate()
            .map(|(i, (name, v))| {
                let spread = |k: usize| match v.len() {
                    1 => 0.0,
                    n => -0.3 + 0.6 * k as f64 / (n - 1) as f64,
                };
                Series {
                    label: name.clone(),
                    points: v.iter().enumerate().map(|(k, &(_, y))| ((i + 1) as f64 + spread(k), y)).collect(),
                    dots: true,
                }
            })
            .collect(),
        x_range: Some((0.5, groups.len() as f64 + 0.5)),
        x_names: groups.iter().map(|g| g.0.clone()).collect(),
        ..Chart::default()
    }
}

#[cfg(test)]
mod seed_figure_tests {
    use super::*;

    #[test]
    fn performance_profile_and_strip_by_hand() {
        let c = performance_profile_chart(
            Metric::OverallAvgReward,
            &[("a".into(), vec![1.0, 2.0, 3.0]), ("b".into(), vec![2.0])],
        );
        let a = &c.series[0].points;
        assert_eq!(
            (a[0].1, a[a.len() - 1].1),
            (1.0, 0.0),
            "all runs above the lowest threshold, none above the highest"
        );
        let at = |pts: &[(f64, f64)], t: f64| pts.iter().find(|p| p.0 > t).unwrap().1;
        assert_eq!(at(a, 2.5), 1.0 / 3.0);
        assert_eq!(at(a, 1.5), 2.0 / 3.0);
        assert_eq!(at(&c.series[1].points, 1.5), 1.0);
        let s = strip_chart(
            Metric::OverallAvgReward,
            &[("a".into(), vec![(0, 1.0), (1, 2.0), (2, 3.0)]), ("b".into(), vec![(0, 5.0)])],
        );
        assert!(s.series.iter().all(|x| x.dots));
        let near = |pts: &[(f64, f64)], expected: &[(f64, f64)]| {
            pts.len() == expected.len()
                && pts.iter().zip(expected).all(|(p, e)| (p.0 - e.0).abs() < 1e-12 && p.1 == e.1)
        };
        assert!(near(&s.series[0].points, &[(0.7, 1.0), (1.0, 2.0), (1.3, 3.0)]), "{:?}", s.series[0].points);
        assert!(near(&s.series[1].points, &[(2.0, 5.0)]), "{:?}", s.series[1].points);
        assert_eq!(s.x_names, ["a", "b"]);
        assert_eq!(s.x_range, Some((0.5, 2.5)));
    }

    #[test]
    fn the_bulk_panel_starts_above_the_fence_and_counts_what_it_leaves_out() {
        // All scores 1 2 3 4 10 and -20: sorted -20 1 2 3 4 10, Q1 = 1.25, Q3 = 3.75, fence
        // 1.25 - 3.75 = -2.5; -20 lies below it.
        let g = [("a".to_string(), vec![1.0, 2.0, 3.0, -20.0]), ("b".to_string(), vec![4.0, 10.0])];
        let bulk =
            performance_profile_bulk_chart(Metric::OverallAvgReward, &g).expect("one score lies below the fence");
        assert!(bulk.title.contains("-2.500") && bulk.title.contains("1 lie below, down to -20.000"), "{}", bulk.title);
        // The thresholds start just below the lowest kept score, 1.0: there a's fraction is 3/4.
        let (t0, _) = bulk.x_range.unwrap();
        assert!(t0 < 1.0 && t0 > 0.0, "{t0}");
        assert_eq!(bulk.series[0].points[0].1, 0.75);
        assert!(
            performance_profile_bulk_chart(Metric::OverallAvgReward, &[("a".into(), vec![1.0, 2.0, 3.0])]).is_none()
        );
    }
}
