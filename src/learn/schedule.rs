//! Linear schedules (epsilon decay, importance-sampling annealing).

use serde::{Deserialize, Serialize};

/// From `start` to `end` over `steps` calls of [`Linear::at`], then `end`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Linear {
    pub start: f64,
    pub end: f64,
    pub steps: u64,
}

impl Linear {
    pub fn at(&self, t: u64) -> f64 {
        if self.steps == 0 || t >= self.steps {
            return self.end;
        }
        self.start + (self.end - self.start) * t as f64 / self.steps as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_then_holds() {
        let s = Linear {
            start: 1.0,
            end: 0.1,
            steps: 10,
        };
        assert_eq!(s.at(0), 1.0);
        assert!((s.at(5) - 0.55).abs() < 1e-12);
        assert_eq!(s.at(10), 0.1);
        assert_eq!(s.at(1000), 0.1);
        assert_eq!(
            Linear {
                start: 0.4,
                end: 1.0,
                steps: 0
            }
            .at(0),
            1.0
        );
    }
}
