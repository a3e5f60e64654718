//! The algorithms by name, with their presets.

use super::hyper::{Hyper, PpoHyper, SacHyper, ValueHyper};
use crate::config::{ConfigError, read_file};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Algo {
    Dqn,
    Ddqn,
    DuelDqn,
    DuelDdqn,
    Sac,
    Ppo,
    C51,
    Rainbow,
}

impl Algo {
    /// In Table 5's order.
    pub const ALL: [Algo; 8] = [
        Algo::Dqn,
        Algo::Ddqn,
        Algo::DuelDqn,
        Algo::DuelDdqn,
        Algo::Sac,
        Algo::Ppo,
        Algo::C51,
        Algo::Rainbow,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Algo::Dqn => "dqn",
            Algo::Ddqn => "ddqn",
            Algo::DuelDqn => "dueldqn",
            Algo::DuelDdqn => "duelddqn",
            Algo::Sac => "sac",
            Algo::Ppo => "ppo",
            Algo::C51 => "c51",
            Algo::Rainbow => "rainbow",
        }
    }

    /// The shipped preset, `config/algorithms/<name>.yaml`.
    pub fn preset_yaml(self) -> &'static str {
        match self {
            Algo::Dqn => include_str!("../../config/algorithms/dqn.yaml"),
            Algo::Ddqn => include_str!("../../config/algorithms/ddqn.yaml"),
            Algo::DuelDqn => include_str!("../../config/algorithms/dueldqn.yaml"),
            Algo::DuelDdqn => include_str!("../../config/algorithms/duelddqn.yaml"),
            Algo::Sac => include_str!("../../config/algorithms/sac.yaml"),
            Algo::Ppo => include_str!("../../config/algorithms/ppo.yaml"),
            Algo::C51 => include_str!("../../config/algorithms/c51.yaml"),
            Algo::Rainbow => include_str!("../../config/algorithms/rainbow.yaml"),
        }
    }

    pub fn preset(self) -> Hyper {
        self.hyper_from_yaml(
            self.preset_yaml(),
            &format!("config/algorithms/{}.yaml", self.name()),
        )
        .expect("shipped presets are valid")
    }

    /// Hyperparameters of this algorithm's family from YAML text.
    pub fn hyper_from_yaml(self, text: &str, origin: &str) -> Result<Hyper, ConfigError> {
        Ok(match self {
            Algo::Ppo => Hyper::Ppo(PpoHyper::from_yaml(text, origin)?),
            Algo::Sac => Hyper::Sac(SacHyper::from_yaml(text, origin)?),
            _ => Hyper::Value(ValueHyper::from_yaml(text, origin)?),
        })
    }

    pub fn hyper_from_file(self, path: &Path) -> Result<Hyper, ConfigError> {
        self.hyper_from_yaml(&read_file(path)?, &path.display().to_string())
    }
}

impl fmt::Display for Algo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, thiserror::Error)]
#[error("unknown algorithm `{0}` (expected one of: {names})", names = Algo::ALL.map(Algo::name).join(", "))]
pub struct UnknownAlgo(pub String);

impl FromStr for Algo {
    type Err = UnknownAlgo;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let norm = s.trim().to_ascii_lowercase().replace(['-', '_'], "");
        Algo::ALL
            .into_iter()
            .find(|a| a.name() == norm)
            .ok_or_else(|| UnknownAlgo(s.to_string()))
    }
}
