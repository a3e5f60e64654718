//! The article's comparison (Section V, Figures 5-8): many training runs per
//! algorithm, aggregated into smoothed per-episode curves and end-of-training
//! numbers. This module is the arithmetic only; [`runs`] reads and checks run
//! directories, [`baselines`] the reference policies' files, [`plot`] draws
//! the figures, [`report`] writes the table and the JSON.

pub mod baselines;
pub mod plot;
pub mod report;
pub mod runs;
pub mod shell;
pub mod sweep;

use serde::Serialize;

/// Taps of the article's smoothing filter (docs/spec.md: `lfilter(b, a=1)`, b = 20 x 1/20).
pub const SMOOTH_TAPS: usize = 20;
/// The end-of-training numbers are means over this many last episodes.
pub const LAST: usize = 10;
/// A curve counts as stabilised only if it stays in its band for at least
/// this many final episodes (docs/decisions/0010-compare-metrics.md).
pub const STABLE_HOLD: usize = 10;
/// The band half-width as a fraction of the curve's range (same note).
pub const STABLE_TOLERANCE: f64 = 0.1;

/// The per-episode metrics of `metrics.csv`, in its column order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Metric {
    Reward,
    Steps,
    Physiological,
    Social,
    SocialReward,
    /// Behaviour changes per minute: what a person sees (not the article's).
    Changes,
}

impl Metric {
    pub const COUNT: usize = 6;
    pub const ALL: [Metric; Self::COUNT] = [
        Metric::Reward,
        Metric::Steps,
        Metric::Physiological,
        Metric::Social,
        Metric::SocialReward,
        Metric::Changes,
    ];

    /// The `metrics.csv` column, also the key in `results.json`.
    pub fn key(self) -> &'static str {
        match self {
            Metric::Reward => "reward",
            Metric::Steps => "steps",
            Metric::Physiological => "physiological_wellbeing",
            Metric::Social => "social_wellbeing",
            Metric::SocialReward => "social_reward",
            Metric::Changes => "changes_per_minute",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Metric::Reward => "reward per episode",
            Metric::Steps => "steps per episode",
            Metric::Physiological => "physiological well-being",
            Metric::Social => "social well-being",
            Metric::SocialReward => "social reward per episode",
            Metric::Changes => "behaviour changes per minute",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// One finished run: the metrics of each episode, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct RunData {
    pub seed: u64,
    pub episodes: Vec<[f64; Metric::COUNT]>,
    pub wall_s: f64,
}

impl RunData {
    pub fn series(&self, m: Metric) -> Vec<f64> {
        self.episodes.iter().map(|e| e[m.index()]).collect()
    }
}

/// The article's smoothing: `scipy.signal.lfilter([1/20] * 20, 1, x)`, a
/// causal 20-point moving average whose state starts at zero, so the first
/// 19 outputs average in zeros (as the article's curves do).
pub fn smooth(x: &[f64]) -> Vec<f64> {
    let k = SMOOTH_TAPS as f64;
    let mut window = 0.0;
    x.iter()
        .enumerate()
        .map(|(n, v)| {
            window += v;
            if n >= SMOOTH_TAPS {
                window -= x[n - SMOOTH_TAPS];
            }
            window / k
        })
        .collect()
}

/// The mean of the last `window` values available at each point (no zero
/// padding): what stabilisation is judged on, free of the filter's ramp.
pub fn trailing_mean(x: &[f64], window: usize) -> Vec<f64> {
    (0..x.len())
        .map(|n| {
            let from = (n + 1).saturating_sub(window);
            let w = &x[from..=n];
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect()
}

/// Mean and sample standard deviation (n - 1); the deviation is NaN (null
/// in JSON) for a single value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
}

pub fn mean_std(xs: &[f64]) -> MeanStd {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let std = if xs.len() < 2 {
        f64::NAN
    } else {
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    MeanStd { mean, std }
}

/// Episodes until the curve stabilises (1-based), or None if it has not by
/// the end. The curve is the per-episode mean over runs; it is judged on its
/// trailing 20-episode mean s. The final value F is s at the last episode;
/// the band is F +- 10% of s's range; the answer is the first episode from
/// which s never leaves the band, provided that leaves at least
/// [`STABLE_HOLD`] episodes in it. Why this definition:
/// docs/decisions/0010-compare-metrics.md.
pub fn stabilisation_episode(curve: &[f64]) -> Option<u32> {
    let s = trailing_mean(curve, SMOOTH_TAPS);
    let last = *s.last()?;
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    let tol = STABLE_TOLERANCE * (hi - lo);
    // The first index after the last one outside the band.
    let first = s
        .iter()
        .rposition(|v| (v - last).abs() > tol)
        .map_or(0, |i| i + 1);
    (s.len() - first >= STABLE_HOLD).then_some(first as u32 + 1)
}

/// Per-episode mean and spread over runs of one metric's smoothed curves.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Curve {
    /// Mean over runs of the smoothed per-run curves (the same as the
    /// smoothed mean: the filter is linear).
    pub mean: Vec<f64>,
    /// Sample standard deviation over runs of the smoothed curves.
    pub std: Vec<f64>,
}

/// One algorithm's aggregate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlgoStats {
    pub runs: usize,
    pub seeds: Vec<u64>,
    pub episodes: usize,
    /// Per metric, over runs, of each run's mean over its last [`LAST`] episodes.
    pub last10: Vec<(Metric, MeanStd)>,
    /// Of the mean reward curve; see [`stabilisation_episode`].
    pub episodes_to_stabilise: Option<u32>,
    /// Training time of one run.
    pub wall_s: MeanStd,
    pub wall_s_total: f64,
    pub curves: Vec<(Metric, Curve)>,
}

impl AlgoStats {
    pub fn last10(&self, m: Metric) -> MeanStd {
        self.last10
            .iter()
            .find(|(k, _)| *k == m)
            .expect("all metrics")
            .1
    }

    pub fn curve(&self, m: Metric) -> &Curve {
        &self
            .curves
            .iter()
            .find(|(k, _)| *k == m)
            .expect("all metrics")
            .1
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AggregateError {
    #[error("no runs to aggregate")]
    NoRuns,
    #[error("seed {seed} has {got} episodes where seed {first_seed} has {want}")]
    Lengths {
        seed: u64,
        got: usize,
        first_seed: u64,
        want: usize,
    },
    #[error("seed {0} has no episodes")]
    Empty(u64),
}

/// Aggregates one algorithm's runs, which must all have the same number of
/// episodes: a shorter run would silently weigh the late episodes less.
pub fn aggregate(runs: &[RunData]) -> Result<AlgoStats, AggregateError> {
    let first = runs.first().ok_or(AggregateError::NoRuns)?;
    let n = first.episodes.len();
    if n == 0 {
        return Err(AggregateError::Empty(first.seed));
    }
    if let Some(r) = runs.iter().find(|r| r.episodes.len() != n) {
        return Err(AggregateError::Lengths {
            seed: r.seed,
            got: r.episodes.len(),
            first_seed: first.seed,
            want: n,
        });
    }
    let last10 = Metric::ALL
        .into_iter()
        .map(|m| {
            let per_run: Vec<f64> = runs
                .iter()
                .map(|r| {
                    let s = r.series(m);
                    let tail = &s[n.saturating_sub(LAST)..];
                    tail.iter().sum::<f64>() / tail.len() as f64
                })
                .collect();
            (m, mean_std(&per_run))
        })
        .collect();
    let curves = Metric::ALL
        .into_iter()
        .map(|m| {
            let smoothed: Vec<Vec<f64>> = runs.iter().map(|r| smooth(&r.series(m))).collect();
            let (mean, std) = (0..n)
                .map(|e| {
                    let at: Vec<f64> = smoothed.iter().map(|c| c[e]).collect();
                    let ms = mean_std(&at);
                    (ms.mean, ms.std)
                })
                .unzip();
            (m, Curve { mean, std })
        })
        .collect();
    let mean_reward: Vec<f64> = (0..n)
        .map(|e| runs.iter().map(|r| r.episodes[e][0]).sum::<f64>() / runs.len() as f64)
        .collect();
    let walls: Vec<f64> = runs.iter().map(|r| r.wall_s).collect();
    Ok(AlgoStats {
        runs: runs.len(),
        seeds: runs.iter().map(|r| r.seed).collect(),
        episodes: n,
        last10,
        episodes_to_stabilise: stabilisation_episode(&mean_reward),
        wall_s: mean_std(&walls),
        wall_s_total: walls.iter().sum(),
        curves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `lfilter` written out: y[n] = sum_k b[k] x[n - k], x before 0 is 0.
    fn direct_lfilter(x: &[f64]) -> Vec<f64> {
        let b = [1.0 / 20.0; 20];
        (0..x.len())
            .map(|n| {
                (0..b.len())
                    .filter(|k| *k <= n)
                    .map(|k| b[k] * x[n - k])
                    .sum()
            })
            .collect()
    }

    #[test]
    fn smoothing_is_the_20_tap_causal_filter() {
        // Irregular values, longer than the filter, with a jump.
        let x: Vec<f64> = (0..57)
            .map(|i| ((i * 37) % 11) as f64 * 13.5 - if i > 30 { 400.0 } else { 0.0 })
            .collect();
        let got = smooth(&x);
        let want = direct_lfilter(&x);
        assert_eq!(got.len(), x.len());
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-9, "{g} vs {w}");
        }
        // Zero initial state: the first output is x[0] / 20.
        assert_eq!(got[0], x[0] / 20.0);
        assert!(smooth(&[]).is_empty());
    }

    #[test]
    fn mean_and_sample_std_by_hand() {
        let ms = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(ms.mean, 5.0);
        // Sum of squares 32 over n - 1 = 7.
        assert!((ms.std - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert!(mean_std(&[3.0]).std.is_nan());
    }

    #[test]
    fn a_step_stabilises_where_its_trailing_mean_enters_the_band() {
        // 0 for 30 episodes, then 100: the trailing mean is 5 (t - 30) for
        // t in 31..=50, F = 100, range 100, band +-10: t >= 48.
        let x: Vec<f64> = (1..=100)
            .map(|t| if t <= 30 { 0.0 } else { 100.0 })
            .collect();
        assert_eq!(stabilisation_episode(&x), Some(48));
    }

    #[test]
    fn a_flat_curve_is_stable_from_the_start() {
        assert_eq!(stabilisation_episode(&[7.0; 100]), Some(1));
    }

    #[test]
    fn a_curve_still_rising_at_the_end_has_not_stabilised() {
        // m_t = t: s_t = t - 9.5 from t = 20, F = 90.5, range 89.5, band
        // +-8.95, so s enters it at t = 92: fewer than 10 episodes before
        // the end.
        let x: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(stabilisation_episode(&x), None);
        // Too short to tell.
        assert_eq!(stabilisation_episode(&[1.0, 2.0, 3.0]), None);
        assert_eq!(stabilisation_episode(&[]), None);
    }

    fn run(seed: u64, rewards: &[f64], wall_s: f64) -> RunData {
        RunData {
            seed,
            episodes: rewards
                .iter()
                .map(|r| [*r, 2.0 * r, 50.0, 90.0, 1.0, 10.0])
                .collect(),
            wall_s,
        }
    }

    #[test]
    fn aggregate_by_hand() {
        // 12 episodes: the last 10 are episodes 3..=12.
        let a: Vec<f64> = (1..=12).map(f64::from).collect(); // last 10 mean 7.5
        let b: Vec<f64> = (1..=12).map(|t| f64::from(t) + 10.0).collect(); // 17.5
        let s = aggregate(&[run(0, &a, 10.0), run(1, &b, 30.0)]).unwrap();
        assert_eq!(s.runs, 2);
        assert_eq!(s.seeds, vec![0, 1]);
        assert_eq!(s.episodes, 12);
        let r = s.last10(Metric::Reward);
        assert_eq!(r.mean, 12.5);
        // Two values 10 apart: sample std 10 / sqrt 2.
        assert!((r.std - 10.0 / 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.last10(Metric::Steps).mean, 25.0);
        assert_eq!(s.last10(Metric::Physiological).mean, 50.0);
        assert_eq!(s.last10(Metric::Physiological).std, 0.0);
        assert_eq!(s.wall_s.mean, 20.0);
        assert_eq!(s.wall_s_total, 40.0);
        // Curve at episode 1: smoothed 1/20 and 11/20, mean 0.3.
        let c = s.curve(Metric::Reward);
        assert!((c.mean[0] - 0.3).abs() < 1e-12);
        assert!((c.std[0] - 0.5 / 2f64.sqrt()).abs() < 1e-12);
        // Too short for the stabilisation test.
        assert_eq!(s.episodes_to_stabilise, None);
    }

    #[test]
    fn runs_of_different_lengths_are_refused() {
        let e = aggregate(&[run(0, &[1.0, 2.0], 1.0), run(4, &[1.0], 1.0)]).unwrap_err();
        assert_eq!(
            e,
            AggregateError::Lengths {
                seed: 4,
                got: 1,
                first_seed: 0,
                want: 2
            }
        );
        assert_eq!(aggregate(&[]).unwrap_err(), AggregateError::NoRuns);
    }
}
