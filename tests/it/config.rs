//! Strict loading of config/model.yaml and config/sim.yaml, and the hash.

use mini_decision::model::config::DEFAULT_MODEL_YAML;
use mini_decision::model::{ConfigError, Model, ModelConfig};
use mini_decision::world::SimConfig;
use mini_decision::world::sim::DEFAULT_SIM_YAML;

fn model_err(yaml: &str) -> String {
    ModelConfig::from_yaml(yaml, "test.yaml")
        .unwrap_err()
        .to_string()
}

fn sim_err(yaml: &str) -> String {
    SimConfig::from_yaml(yaml, "sim.yaml", &Model::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn the_shipped_files_load() {
    let m = ModelConfig::from_yaml(DEFAULT_MODEL_YAML, "model.yaml").unwrap();
    assert_eq!(m.processes.social_entertainment.variation, -0.3);
    assert_eq!(m.actions.request_affect.success_chance, 0.7);
    SimConfig::from_yaml(DEFAULT_SIM_YAML, "sim.yaml", &Model::default()).unwrap();
}

#[test]
fn a_missing_key_is_named() {
    let yaml = DEFAULT_MODEL_YAML.replace(
        "  stress:                { variation: 0.1,  ideal: 0,   stimulus: none,      alpha: 0 }\n",
        "",
    );
    let e = model_err(&yaml);
    assert!(
        e.contains("test.yaml") && e.contains("processes") && e.contains("missing field `stress`"),
        "{e}"
    );
}

#[test]
fn an_unknown_field_is_named() {
    let yaml = DEFAULT_MODEL_YAML.replace("  dark_below: 5.0", "  dark_below: 5.0\n  darkness: 3");
    let e = model_err(&yaml);
    assert!(
        e.contains("stimuli") && e.contains("unknown field `darkness`"),
        "{e}"
    );
    let yaml = DEFAULT_MODEL_YAML.replace("energy: 2.3", "enrgy: 2.3");
    let e = model_err(&yaml);
    assert!(
        e.contains("actions.wait.effects") && e.contains("enrgy"),
        "{e}"
    );
}

#[test]
fn an_out_of_range_value_is_named() {
    for (from, to, key) in [
        (
            "success_chance: 0.7",
            "success_chance: 1.7",
            "actions.request_affect.success_chance",
        ),
        (
            "ideal: 100, stimulus: none",
            "ideal: 101, stimulus: none",
            "processes.energy.ideal",
        ),
        (
            "death_deficit: 100.0",
            "death_deficit: 0",
            "reward.death_deficit",
        ),
        ("step_seconds: 0.5", "step_seconds: .nan", "step_seconds"),
        ("clears: reminder", "clears: activity", "actions"),
    ] {
        let e = model_err(&DEFAULT_MODEL_YAML.replacen(from, to, 1));
        assert!(e.contains(key), "{key}: {e}");
    }
    for (from, to, key) in [
        (
            "arrive_chance: 0.001",
            "arrive_chance: -0.1",
            "user.arrive_chance",
        ),
        (
            "lighted_steps: [200, 400]",
            "lighted_steps: [400, 200]",
            "light.lighted_steps",
        ),
        (
            "lighted_intensity: [30.0, 100.0]",
            "lighted_intensity: [3.0, 100.0]",
            "light.lighted_intensity",
        ),
        (
            "{ low: 1.0, moderate: 1.0, high: 1.0 }",
            "{ low: 0, moderate: 0, high: 0 }",
            "agenda.priority_weights",
        ),
    ] {
        let e = sim_err(&DEFAULT_SIM_YAML.replacen(from, to, 1));
        assert!(e.contains(key), "{key}: {e}");
    }
}

#[test]
fn a_wrong_type_and_broken_yaml_are_clear() {
    let e = model_err(&DEFAULT_MODEL_YAML.replacen("alpha: 0 }", "alpha: lots }", 1));
    assert!(
        e.contains("processes.stress.alpha") && e.contains("invalid type"),
        "{e}"
    );
    let e = model_err("step_seconds: [");
    assert!(e.contains("line"), "{e}");
}

#[test]
fn an_unreadable_file_names_the_path() {
    let e = ModelConfig::from_file(std::path::Path::new("/nonexistent/model.yaml")).unwrap_err();
    assert!(matches!(e, ConfigError::Read { .. }));
    assert!(e.to_string().contains("/nonexistent/model.yaml"));
}

#[test]
fn the_hash_ignores_layout_but_not_numbers() {
    let base = ModelConfig::default().sha256();
    assert_eq!(base.len(), 64);
    // Comments and blank lines do not count.
    let commented = format!("# a comment\n\n{DEFAULT_MODEL_YAML}\n# trailing\n");
    assert_eq!(
        ModelConfig::from_yaml(&commented, "x").unwrap().sha256(),
        base
    );
    // Key order does not count.
    let reordered = DEFAULT_MODEL_YAML.replace(
        "{ effects: { energy: -0.4, social_entertainment: 2.8 }, needs: user }",
        "{ needs: user, effects: { social_entertainment: 2.8, energy: -0.4 } }",
    );
    assert_ne!(reordered, DEFAULT_MODEL_YAML);
    assert_eq!(
        ModelConfig::from_yaml(&reordered, "x").unwrap().sha256(),
        base
    );
    // A number does.
    let changed = DEFAULT_MODEL_YAML.replacen("variation: 0.2,", "variation: 0.21,", 1);
    assert_ne!(
        ModelConfig::from_yaml(&changed, "x").unwrap().sha256(),
        base
    );
}

/// `config/algorithms/drive-reward/` (the comparison under the drive reward,
/// docs/results.md) parses, and differs from its preset in the categorical
/// support alone.
#[test]
fn the_drive_reward_presets_change_only_the_support() {
    use mini_decision::learn::algo::Algo;
    use mini_decision::learn::hyper::Hyper;
    for algo in [Algo::C51, Algo::Rainbow] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!(
            "config/algorithms/drive-reward/{}.yaml",
            algo.name()
        ));
        let (Hyper::Value(mut drive), Hyper::Value(preset)) =
            (algo.hyper_from_file(&path).unwrap(), algo.preset())
        else {
            panic!("{algo} is a value learner");
        };
        let support = drive.distributional.clone().expect("a categorical head");
        assert!(support.v_max >= 200.0, "{algo}: {support:?}");
        drive.distributional = preset.distributional.clone();
        assert_eq!(drive, preset, "{algo}");
    }
}

/// The committed recipe (decision 0031) is the shipped one with its hold and
/// what counts decisions instead of steps, and nothing else.
#[test]
fn the_committed_recipe_changes_only_the_hold_and_what_counts_decisions() {
    use mini_decision::learn::algo::Algo;
    use mini_decision::learn::hyper::Hyper;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let load = |p: &str| match Algo::Rainbow.hyper_from_file(&root.join(p)).unwrap() {
        Hyper::Value(h) => h,
        _ => panic!("rainbow is a value learner"),
    };
    let mut held = load("docs/results/commitment/rainbow-hold6-train.yaml");
    let shipped = load("models/rainbow-train.yaml");
    assert_eq!(held.action_repeat, Some(6));
    assert!(
        (held.gamma - shipped.gamma.powi(6)).abs() < 1e-3,
        "{}",
        held.gamma
    );
    held.action_repeat = None;
    held.gamma = shipped.gamma;
    held.train_every = shipped.train_every;
    held.epsilon = shipped.epsilon;
    held.learning_rate_decay = shipped.learning_rate_decay;
    held.prioritized = shipped.prioritized.clone();
    assert_eq!(held, shipped);
}
