//! `policy select`: candidate policy files played greedily on the same
//! simulated episodes, the best kept ([`super::best`]).

use super::{Floors, Score, best, run_episodes};
use crate::env::{Env, EnvOptions};
use crate::model::Model;
use crate::policy::onnx::{OnnxPolicy, PolicyError};
use crate::policy::{Held, Policy};
use crate::world::SimConfig;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A candidate: its file, the bytes that were validated (what is copied
/// when it is selected, not a second read) and the policy.
pub struct Candidate {
    pub file: PathBuf,
    pub bytes: Vec<u8>,
    pub policy: OnnxPolicy,
}

impl Candidate {
    pub fn load(file: &Path) -> Result<Candidate, PolicyError> {
        let bytes = std::fs::read(file).map_err(|e| PolicyError {
            origin: file.display().to_string(),
            problem: format!("cannot read: {e}"),
        })?;
        let policy = OnnxPolicy::from_bytes(&bytes, &file.display().to_string())?;
        Ok(Candidate {
            file: file.to_path_buf(),
            bytes,
            policy,
        })
    }
}

/// The episodes every candidate plays: episode i is seeded `seed + i`.
#[derive(Clone, Copy, Debug)]
pub struct Episodes {
    pub count: u32,
    pub seed: u64,
    pub options: EnvOptions,
}

/// Every candidate's score on the same episodes (one candidate per core),
/// and the one [`best`] keeps among those `floors` accept.
pub fn select(
    candidates: Vec<Candidate>,
    model: &Arc<Model>,
    sim: &SimConfig,
    episodes: Episodes,
    floors: &Floors,
) -> (Vec<(Candidate, Score)>, Option<usize>) {
    assert!(episodes.count >= 1, "at least one episode");
    let scored: Vec<(Candidate, Score)> = candidates
        .into_par_iter()
        .map(|mut c| {
            let mut env = Env::new(model.clone(), sim.clone(), episodes.options);
            // Each file as it will run: held as long as it says.
            let hold = c.policy.hold_steps();
            let mut policy = Held::new(&mut c.policy, hold, model);
            let played = run_episodes(
                &mut env,
                &mut policy,
                episodes.count,
                episodes.seed,
                |_, _, _| {},
            );
            let score = Score::of(&played).expect("at least one episode");
            (c, score)
        })
        .collect();
    let scores: Vec<Score> = scored.iter().map(|(_, s)| *s).collect();
    let chosen = best(&scores, floors);
    (scored, chosen)
}
