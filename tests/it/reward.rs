//! The reward option (decision 0022): under the article's Eq. 5 a policy
//! that banks deficits for the +1 bonus out-earns the heuristic while keeping
//! Mini less well; under the drive-reduction reward it earns less.

use mini_decision::env::{Env, EnvOptions, MeanSummary};
use mini_decision::eval::run_episodes;
use mini_decision::model::{Action, Model, ModelConfig, Observation, Process, RewardKind};
use mini_decision::policy::{Decision, Heuristic, Policy, PolicyError, Situation};
use mini_decision::world::SimConfig;
use std::sync::Arc;

/// Milking the bonus, as the shipped article-reward Rainbow does: the bonus
/// pays any reduction of the dominant deficit, however small, so reduce it
/// as slowly as possible and it pays again and again. Here: the heuristic,
/// except that in the dark, with energy the most intense motivation, it
/// sleeps (energy +0.2 a step net) instead of waiting (+2.1).
struct Banker(Heuristic);

impl Policy for Banker {
    fn name(&self) -> &str {
        "banker"
    }

    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        let obs: &Observation = situation.observation;
        let energy = Process::Energy.index();
        let dominant = (0..7).all(|i| obs[i] <= obs[energy]);
        Ok(Decision::action(
            if obs[7] < 0.5 && dominant && obs[energy] > 0.0 {
                Action::Sleep
            } else {
                self.0.choose(obs)
            },
        ))
    }
}

fn model(kind: RewardKind) -> Arc<Model> {
    let mut config = ModelConfig::default();
    config.reward.kind = kind;
    Arc::new(Model::new(config))
}

fn play(model: &Arc<Model>, policy: &mut dyn Policy) -> MeanSummary {
    let mut env = Env::new(model.clone(), SimConfig::default(), EnvOptions::default());
    let episodes = run_episodes(&mut env, policy, 40, 0, |_, _, _| {});
    MeanSummary::of(&episodes).unwrap()
}

const DRIVE: RewardKind = RewardKind::Drive {
    exponent: 2.0,
    scale: 100.0,
    depleting_exponent: None,
};

#[test]
fn banking_pays_under_the_article_reward_and_not_under_the_drive() {
    // Exponent 1.1 (scale 42) is the shipped recipe's drive, 1 the one before.
    let drive = |exponent, scale| RewardKind::Drive {
        exponent,
        scale,
        depleting_exponent: None,
    };
    for (kind, banking_pays) in [
        (RewardKind::Article, true),
        (DRIVE, false),
        (drive(1.0, 40.0), false),
        (drive(1.1, 42.0), false),
    ] {
        let m = model(kind);
        let heuristic = play(&m, &mut Heuristic::new(&m));
        let banker = play(&m, &mut Banker(Heuristic::new(&m)));
        eprintln!("{kind:?}: heuristic {heuristic:?}\n  banker {banker:?}");
        // The same behaviour whatever it is paid: the banker keeps Mini less well.
        assert!(
            banker.physiological_wellbeing < heuristic.physiological_wellbeing - 0.5,
            "{kind:?}: banker {banker:?}, heuristic {heuristic:?}"
        );
        assert_eq!(
            banker.reward > heuristic.reward,
            banking_pays,
            "{kind:?}: banker earns {}, heuristic {}",
            banker.reward,
            heuristic.reward
        );
    }
}

#[test]
fn the_drive_reward_telescopes_and_pays_no_bonus() {
    // Undiscounted, the drive terms add up to D(first) - D(last): what is
    // left is the social reward and the death penalty.
    let m = model(DRIVE);
    let mut env = Env::new(m.clone(), SimConfig::default(), EnvOptions::default());
    env.reset(Some(3));
    let first = m.drive(&m.derive(env.state()).deficits);
    let mut policy = Heuristic::new(&m);
    let mut reward = 0.0;
    let (social, death) = loop {
        let s = env.step(policy.act(&env.observation())).unwrap();
        reward += s.reward;
        if let Some(e) = s.info.episode {
            let penalty = if s.terminated {
                m.config().reward.death_penalty
            } else {
                0.0
            };
            break (e.social_reward, penalty);
        }
    };
    let last = m.drive(&m.derive(env.state()).deficits);
    let expected = first - last + social + death;
    assert!((reward - expected).abs() < 1e-6, "{reward} vs {expected}");
}

#[test]
fn the_article_reward_is_the_default_and_keeps_the_model_hash() {
    let config = ModelConfig::default();
    assert_eq!(config.reward.kind, RewardKind::Article);
    // The hash shipped policies record, from before the option existed.
    assert_eq!(
        Model::new(config.clone()).config_sha256(),
        "1bb65dcb64f8954eb707f9861e8722254714b43a905f03b1255995ca723d71d7"
    );
    let mut drive = config;
    drive.reward.kind = DRIVE;
    assert_ne!(
        Model::new(drive).config_sha256(),
        "1bb65dcb64f8954eb707f9861e8722254714b43a905f03b1255995ca723d71d7"
    );
}

#[test]
fn the_drive_is_written_in_yaml_as_a_one_key_map() {
    let yaml = std::fs::read_to_string("config/model.yaml")
        .unwrap()
        .replace("kind: article", "kind: {drive: {exponent: 2, scale: 100}}");
    let config = ModelConfig::from_yaml(&yaml, "test").unwrap();
    assert_eq!(config.reward.kind, DRIVE);
    let bad = yaml.replace("exponent: 2,", "exponent: 0.5,");
    let err = ModelConfig::from_yaml(&bad, "test")
        .unwrap_err()
        .to_string();
    assert!(err.contains("reward.kind.drive.exponent"), "{err}");
}

#[test]
fn with_depleting_exponent_1_the_drive_is_physwb_near_the_ideal() {
    // Eq. 7 weighs a deficit d of a process whose ideal is 100 by
    // (100 - d) / 100, of one whose ideal is 0 by d / 100. Exponents 1 and
    // 2 (scale 100) give D = 7 (100 - PhysWb) + the squares of the
    // depleting deficits over 100: the same order of states near the ideal.
    let m = model(RewardKind::Drive {
        exponent: 2.0,
        scale: 100.0,
        depleting_exponent: Some(1.0),
    });
    let deficits = [30.0, 5.0, 10.0, 2.0, 0.0, 20.0, 8.0];
    let derived = m.derive(&m.state_with_deficits(deficits, 50.0, 0.0));
    let squares: f64 = Process::ALL
        .iter()
        .filter(|&&p| m.ideal(p) >= 50.0)
        .map(|&p| deficits[p.index()].powi(2) / 100.0)
        .sum();
    let expected = 7.0 * (100.0 - derived.phys_wb) + squares;
    assert!((m.drive(&derived.deficits) - expected).abs() < 1e-9);
    // Without it, every process has `exponent`.
    let plain = model(DRIVE);
    let all_squares: f64 = deficits.iter().map(|d| d * d / 100.0).sum();
    assert!((plain.drive(&derived.deficits) - all_squares).abs() < 1e-9);
}

#[test]
fn the_depleting_exponent_is_optional_and_checked() {
    let yaml = std::fs::read_to_string("config/model.yaml")
        .unwrap()
        .replace(
            "kind: article",
            "kind: {drive: {exponent: 2, depleting_exponent: 1, scale: 100}}",
        );
    let config = ModelConfig::from_yaml(&yaml, "test").unwrap();
    assert_eq!(
        config.reward.kind,
        RewardKind::Drive {
            exponent: 2.0,
            scale: 100.0,
            depleting_exponent: Some(1.0)
        }
    );
    let bad = yaml.replace("depleting_exponent: 1,", "depleting_exponent: 0,");
    let err = ModelConfig::from_yaml(&bad, "test")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("reward.kind.drive.depleting_exponent"),
        "{err}"
    );
}
