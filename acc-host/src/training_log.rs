//! `training_log.csv`: one row per training episode. The trainer writes it; figures, the
//! protocol's progress and comparisons read it, all through [`LogRow`].
//!
//! Each learner writes its own statistics: a `sac` run SAC's losses ([`LogRow`], also what its
//! checkpoints keep), a `dagger` run its fit error ([`FitRow`]: the columns `step, episode, level,
//! episode_return, mean_reward, fit_error`). [`read`] reads either as [`LogRow`]s, a DAgger log's
//! with no SAC statistics. (DAgger logs written before `fit_error` had a column of its own carry
//! the fit error in `actor_loss`.)

use std::path::Path;

use acc_core::profile::Level;
use serde::{Deserialize, Serialize};

use crate::{Error, Result, files};

/// One row of `training_log.csv`; the columns are the fields, in this order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogRow {
    /// Global step at the episode's end.
    pub step: u64,
    /// 0-based episode number.
    pub episode: u64,
    /// The episode's level.
    pub level: Level,
    /// Sum of the episode's rewards.
    pub episode_return: f64,
    /// Mean step reward of the episode.
    pub mean_reward: f64,
    /// Mean critic loss over the episode's gradient steps (empty before learning starts).
    pub critic_loss: Option<f64>,
    /// Mean actor loss.
    pub actor_loss: Option<f64>,
    /// Mean entropy coefficient.
    pub ent_coef: Option<f64>,
}

/// One row of a `dagger` run's `training_log.csv`: the episode, and the fit error of the round it
/// ended (none for the other episodes of a round).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitRow {
    /// Global step at the episode's end.
    pub step: u64,
    /// 0-based episode number.
    pub episode: u64,
    /// The episode's level.
    pub level: Level,
    /// Sum of the episode's rewards.
    pub episode_return: f64,
    /// Mean step reward of the episode.
    pub mean_reward: f64,
    /// The mean squared error of the refit after the round this episode ended, (m/s²)².
    pub fit_error: Option<f64>,
}

impl From<&FitRow> for LogRow {
    /// The episode, with no SAC statistics.
    fn from(r: &FitRow) -> Self {
        LogRow {
            step: r.step,
            episode: r.episode,
            level: r.level,
            episode_return: r.episode_return,
            mean_reward: r.mean_reward,
            critic_loss: None,
            actor_loss: None,
            ent_coef: None,
        }
    }
}

/// The CSV text of `rows`, with its header.
pub fn to_csv<R: Serialize>(rows: &[R]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row).expect("a log row always serialises into memory");
    }
    w.into_inner().expect("writing into memory cannot fail")
}

/// Writes `rows` (SAC's [`LogRow`]s or DAgger's [`FitRow`]s) to `path` atomically.
pub fn write<R: Serialize>(path: &Path, rows: &[R]) -> Result<()> {
    files::write_atomic(path, &to_csv(rows))
}

/// Reads a training log of either learner (a DAgger log's rows with no SAC statistics). Errors
/// name the file and the line.
pub fn read(path: &Path) -> Result<Vec<LogRow>> {
    let bytes = files::read(path)?;
    let bad = |e: csv::Error| Error::Csv { path: path.into(), message: e.to_string() };
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    if reader.headers().map_err(bad)?.iter().any(|h| h == "fit_error") {
        return Ok(rows::<FitRow>(path, &bytes)?.iter().map(LogRow::from).collect());
    }
    rows(path, &bytes)
}

/// Reads a `dagger` run's training log with its fit errors. Errors name the file and the line.
pub fn read_fit(path: &Path) -> Result<Vec<FitRow>> {
    rows(path, &files::read(path)?)
}

/// The rows of the CSV text `bytes` (the file `path`, for errors).
fn rows<R: serde::de::DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<Vec<R>> {
    let bad = |e: csv::Error| Error::Csv { path: path.into(), message: e.to_string() };
    csv::Reader::from_reader(bytes).deserialize().map(|row| row.map_err(bad)).collect()
}

/// The step of the last complete row of a log that may be being written (0 when the log is
/// missing, empty or unreadable): for progress displays, never for results.
pub fn last_step(path: &Path) -> u64 {
    read(path).ok().and_then(|rows| rows.last().map(|r| r.step)).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors_name_the_line() {
        let rows = vec![
            LogRow {
                step: 50,
                episode: 0,
                level: Level::Easy,
                episode_return: -12.5,
                mean_reward: -0.25,
                critic_loss: None,
                actor_loss: None,
                ent_coef: None,
            },
            LogRow {
                step: 100,
                episode: 1,
                level: Level::Difficult,
                episode_return: -3.0,
                mean_reward: -0.06,
                critic_loss: Some(0.5),
                actor_loss: Some(-1.0),
                ent_coef: Some(0.9),
            },
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("training_log.csv");
        write(&path, &rows).unwrap();
        assert_eq!(read(&path).unwrap(), rows);
        assert_eq!(last_step(&path), 100);
        let text = String::from_utf8(to_csv(&rows)).unwrap();
        assert!(text.starts_with("step,episode,level,episode_return,mean_reward,critic_loss,actor_loss,ent_coef\n"));
        std::fs::write(&path, text.replace("-0.06", "x")).unwrap();
        let msg = read(&path).unwrap_err().to_string();
        assert!(msg.contains("training_log.csv") && msg.contains("line: 3"), "{msg}");
        assert_eq!(last_step(&dir.path().join("missing.csv")), 0);
    }

    #[test]
    fn a_dagger_log_has_its_fit_error_and_reads_as_episodes() {
        let fit = |step, fit_error| FitRow {
            step,
            episode: step / 100 - 1,
            level: Level::Medium,
            episode_return: -30.0,
            mean_reward: -0.3,
            fit_error,
        };
        let rows = vec![fit(100, None), fit(200, Some(0.125))];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("training_log.csv");
        write(&path, &rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            "step,episode,level,episode_return,mean_reward,fit_error\n100,0,medium,-30.0,-0.3,\n200,1,medium,-30.0,-0.3,0.125\n"
        );
        assert_eq!(read_fit(&path).unwrap(), rows);
        let episodes = read(&path).unwrap();
        assert_eq!(episodes, rows.iter().map(LogRow::from).collect::<Vec<_>>());
        assert_eq!(last_step(&path), 200);
    }
}
