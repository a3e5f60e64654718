//! The algorithms by name, with their presets.

use super::hyper::ValueHyper;
use std::fmt;
use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Algo {
    Dqn,
    Ddqn,
    DuelDqn,
    DuelDdqn,
    C51,
    Rainbow,
}

impl Algo {
    pub const ALL: [Algo; 6] = [
        Algo::Dqn,
        Algo::Ddqn,
        Algo::DuelDqn,
        Algo::DuelDdqn,
        Algo::C51,
        Algo::Rainbow,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Algo::Dqn => "dqn",
            Algo::Ddqn => "ddqn",
            Algo::DuelDqn => "dueldqn",
            Algo::DuelDdqn => "duelddqn",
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
            Algo::C51 => include_str!("../../config/algorithms/c51.yaml"),
            Algo::Rainbow => include_str!("../../config/algorithms/rainbow.yaml"),
        }
    }

    pub fn preset(self) -> ValueHyper {
        ValueHyper::from_yaml(
            self.preset_yaml(),
            &format!("config/algorithms/{}.yaml", self.name()),
        )
        .expect("shipped presets are valid")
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
