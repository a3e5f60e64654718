//! `metrics.csv`, a training run's per-episode record: one row type, written
//! by `train` and read by the comparison, so the layout lives in one place.

use super::offpolicy::EpisodeRecord;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::io::Write;

/// One training episode; the field order is the column order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// 1-based.
    pub episode: u32,
    pub reward: f64,
    pub steps: u32,
    pub physiological_wellbeing: f64,
    pub social_wellbeing: f64,
    pub social_reward: f64,
    /// Behaviour changes per minute (`NaN` in files written before it was
    /// recorded: they lack the column).
    #[serde(default = "unknown")]
    pub changes_per_minute: f64,
    /// Environment steps since training began.
    pub env_steps: u64,
    pub wall_s: f64,
}

fn unknown() -> f64 {
    f64::NAN
}

impl MetricsRow {
    /// The row of a Mini episode (none for other tasks, which carry no
    /// metrics).
    pub fn of(r: &EpisodeRecord) -> Option<Self> {
        let m = r.metrics?;
        Some(Self {
            episode: r.episode,
            reward: r.reward,
            steps: r.steps,
            physiological_wellbeing: m.physiological_wellbeing,
            social_wellbeing: m.social_wellbeing,
            social_reward: m.social_reward,
            env_steps: r.env_steps,
            // Milliseconds are plenty, and keep the file short.
            wall_s: (r.wall_s * 1000.0).round() / 1000.0,
            // As wall_s: a thousandth is plenty.
            changes_per_minute: (m.changes_per_minute * 1000.0).round() / 1000.0,
        })
    }

    /// The four metrics, the social reward and the behaviour changes per
    /// minute: the comparison's inputs, in its order.
    pub fn comparison_metrics(&self) -> [f64; 6] {
        [
            self.reward,
            self.steps as f64,
            self.physiological_wellbeing,
            self.social_wellbeing,
            self.social_reward,
            self.changes_per_minute,
        ]
    }
}

/// The header line, as the writer puts it.
pub const HEADER: &str = "episode,reward,steps,physiological_wellbeing,social_wellbeing,social_reward,changes_per_minute,env_steps,wall_s";

/// The header of files written before the behaviour metrics; still read.
const HEADER_BEFORE_BEHAVIOUR: &str =
    "episode,reward,steps,physiological_wellbeing,social_wellbeing,social_reward,env_steps,wall_s";

/// Writes rows, flushing each: a run cut short keeps every episode it ended.
pub struct MetricsWriter<W: Write> {
    csv: csv::Writer<W>,
}

impl<W: Write> MetricsWriter<W> {
    /// Starts the file with its header.
    pub fn new(out: W) -> Result<Self> {
        let mut csv = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(out);
        csv.write_record(HEADER.split(','))?;
        csv.flush()?;
        Ok(Self { csv })
    }

    pub fn write(&mut self, row: &MetricsRow) -> Result<()> {
        self.csv.serialize(row)?;
        self.csv.flush()?;
        Ok(())
    }

    /// The underlying writer (for a writer into memory).
    pub fn into_inner(self) -> Result<W> {
        self.csv.into_inner().map_err(|e| e.into_error().into())
    }
}

/// Reads `metrics.csv`, checking the header, that every value is finite and
/// that episodes run 1, 2, 3, ...
pub fn read(text: &str) -> Result<Vec<MetricsRow>> {
    let mut csv = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header = csv.headers()?.iter().collect::<Vec<_>>().join(",");
    let recorded = header == HEADER;
    if !recorded && header != HEADER_BEFORE_BEHAVIOUR {
        bail!("header is `{header}`, expected `{HEADER}`");
    }
    let mut rows = Vec::new();
    for (i, row) in csv.deserialize::<MetricsRow>().enumerate() {
        let line = i + 2;
        let row = row.with_context(|| format!("line {line}"))?;
        let values = [
            row.reward,
            row.physiological_wellbeing,
            row.social_wellbeing,
            row.social_reward,
            row.wall_s,
            if recorded {
                row.changes_per_minute
            } else {
                0.0
            },
        ];
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            bail!("line {line}: {v} is not finite");
        }
        if row.episode as usize != i + 1 {
            bail!("line {line} is episode {}, expected {}", row.episode, i + 1);
        }
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(episode: u32) -> MetricsRow {
        MetricsRow {
            episode,
            reward: 1.5,
            steps: 300,
            physiological_wellbeing: 97.25,
            social_wellbeing: 99.5,
            social_reward: 0.25,
            env_steps: 300 * episode as u64,
            wall_s: 0.125,
            changes_per_minute: 12.5,
        }
    }

    #[test]
    fn rows_round_trip_through_the_file() {
        let mut w = MetricsWriter::new(Vec::new()).unwrap();
        w.write(&row(1)).unwrap();
        w.write(&row(2)).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert!(text.starts_with(&format!("{HEADER}\n")), "{text}");
        assert_eq!(read(&text).unwrap(), vec![row(1), row(2)]);
    }

    #[test]
    fn files_from_before_the_behaviour_column_still_read() {
        let rows = read(&format!(
            "{HEADER_BEFORE_BEHAVIOUR}\n1,1.5,300,97.25,99.5,0.25,300,0.125\n"
        ))
        .unwrap();
        assert!(rows[0].changes_per_minute.is_nan());
        assert_eq!(rows[0].reward, 1.5);
    }

    #[test]
    fn bad_files_name_the_line() {
        let cases = [
            ("episode,reward\n1,2\n", "header is"),
            (
                &format!("{HEADER}\n2,1,1,1,1,1,1,1,1\n"),
                "line 2 is episode 2, expected 1",
            ),
            (&format!("{HEADER}\n1,NaN,1,1,1,1,1,1,1\n"), "not finite"),
            (&format!("{HEADER}\n1,x,1,1,1,1,1,1,1\n"), "line 2"),
            (&format!("{HEADER}\n1,1,1,1\n"), "line 2"),
            (&format!("{HEADER}\n1,1,1,1,1,1,inf,1,1\n"), "not finite"),
        ];
        for (text, want) in cases {
            let err = format!("{:#}", read(text).unwrap_err());
            assert!(err.contains(want), "{text:?}: {err}");
        }
    }
}
