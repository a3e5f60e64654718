//! Mutation fuzzing of every decoder that reads outside bytes: each is fed
//! real samples (the fixture bag's messages, the shipped policies, the
//! configs, a saved state, `--ros-args`) with bytes flipped, inserted,
//! deleted and cut, and must answer with a value or an error, never a panic
//! or an abort. A seeded ChaCha stream picks the mutations, so a failure is
//! reproduced by its case number. `cargo test` runs a short budget;
//! `MINI_DECISION_FUZZ_SCALE=K cargo test --release --test it fuzz::` K times as many.
//! The same seeds start the coverage-guided fuzzers (`fuzz/`): with
//! `MINI_DECISION_FUZZ_CORPUS=DIR` these tests also write them, per target,
//! under `DIR/<target>/` (`fuzz/run.sh` does).

use mini_decision::bag::{InputTopics, read_inputs};
use mini_decision::decision::SavedState;
use mini_decision::model::{Model, ModelConfig};
use mini_decision::msg::{self, Topics, cdr};
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::ros::args::RosArgs;
use mini_decision::ros::params::NodeConfig;
use mini_decision::world::SimConfig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// The short budget, times `MINI_DECISION_FUZZ_SCALE` (1 by default).
fn cases(short: usize) -> usize {
    let scale: usize = std::env::var("MINI_DECISION_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    short * scale
}

/// `seed` with a few random edits.
fn mutate(rng: &mut ChaCha8Rng, seed: &[u8]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..rng.random_range(1..=8) {
        let at = if b.is_empty() {
            0
        } else {
            rng.random_range(0..b.len())
        };
        match rng.random_range(0..6) {
            0 | 1 if !b.is_empty() => b[at] ^= 1 << rng.random_range(0..8),
            2 if !b.is_empty() => b[at] = rng.random(),
            3 => b.insert(at, rng.random()),
            4 if !b.is_empty() => {
                b.remove(at);
            }
            5 => {
                // An interesting integer: lengths and counts live in them.
                let v: u32 = [0, 1, 0x7fff_ffff, 0xffff_ffff, 0x8000_0000][rng.random_range(0..5)];
                let end = (at + 4).min(b.len());
                let len = end - at;
                b[at..end].copy_from_slice(&v.to_le_bytes()[..len]);
            }
            _ => b.truncate(at),
        }
    }
    b
}

/// With `MINI_DECISION_FUZZ_CORPUS` set, writes `seeds` (each after
/// `prefix`) as the seed corpus of the coverage-guided target `target`.
fn corpus(target: &str, prefix: &[u8], seeds: &[Vec<u8>]) {
    let Some(dir) = std::env::var_os("MINI_DECISION_FUZZ_CORPUS") else {
        return;
    };
    let dir = PathBuf::from(dir).join(target);
    std::fs::create_dir_all(&dir).unwrap();
    for (k, s) in seeds.iter().enumerate() {
        let bytes = [prefix, s].concat();
        let name = format!("seed-{}-{k}", prefix.first().copied().unwrap_or(0));
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

/// Runs `decode` on `n` mutants of each seed; a panic names the case.
fn fuzz(name: &str, seeds: &[Vec<u8>], n: usize, mut decode: impl FnMut(&[u8])) {
    let mut rng = ChaCha8Rng::seed_from_u64(0xF022);
    for case in 0..n {
        let seed = &seeds[case % seeds.len()];
        let input = mutate(&mut rng, seed);
        let ok = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| decode(&input)));
        assert!(
            ok.is_ok(),
            "{name}: case {case} panicked (input {} bytes)",
            input.len()
        );
    }
}

/// The CDR payloads of the fixture bag's input messages, per type.
fn bag_samples() -> [Vec<Vec<u8>>; 4] {
    let bag = read_inputs(
        &PathBuf::from("tests/data/session-2min-seed3.mcap"),
        &InputTopics::from(&Topics::default()),
    )
    .unwrap();
    let mut out: [Vec<Vec<u8>>; 4] = Default::default();
    for m in &bag.messages {
        match m.input.as_ref().unwrap() {
            mini_decision::decision::Input::Faces(x) => out[0].push(cdr::encode(x)),
            mini_decision::decision::Input::Light(x) => out[1].push(cdr::encode(x)),
            mini_decision::decision::Input::Touch(x) => out[2].push(cdr::encode(x)),
            mini_decision::decision::Input::Agenda(x) => out[3].push(cdr::encode(x)),
            mini_decision::decision::Input::Behaviour(_) => unreachable!("a bag of inputs only"),
        }
    }
    for v in &mut out {
        v.truncate(64);
        assert!(!v.is_empty());
    }
    out
}

#[test]
fn subscribed_messages_decode_or_refuse() {
    let [faces, light, touch, agenda] = bag_samples();
    for (k, seeds) in [&faces, &light, &touch, &agenda].into_iter().enumerate() {
        corpus("cdr_inputs", &[k as u8], &seeds[..seeds.len().min(8)]);
    }
    let n = cases(3000);
    fuzz("faces", &faces, n, |b| {
        let _ = cdr::decode::<msg::Detection2DArray>(b);
    });
    fuzz("light", &light, n, |b| {
        let _ = cdr::decode::<msg::Illuminance>(b);
    });
    fuzz("touch", &touch, n, |b| {
        let _ = cdr::decode::<msg::Touch>(b);
    });
    fuzz("agenda", &agenda, n, |b| {
        let _ = cdr::decode::<msg::AgendaEvent>(b);
    });
    let report = cdr::encode(&msg::BehaviourReport {
        tick: 42,
        action: msg::ActionCommand::ACTION_TALK,
        action_name: "talk".into(),
        status: msg::BehaviourReport::STATUS_REFUSED,
        message: "the user is busy".into(),
        ..Default::default()
    });
    corpus("cdr_inputs", &[5], std::slice::from_ref(&report));
    fuzz("behaviour report", &[report], n, |b| {
        let _ = cdr::decode::<msg::BehaviourReport>(b);
    });
}

#[test]
fn bags_read_or_refuse() {
    let fixture = std::fs::read("tests/data/session-2min-seed3.mcap").unwrap();
    let path = std::env::temp_dir().join(format!("mini-fuzz-{}.mcap", std::process::id()));
    let topics = InputTopics::from(&Topics::default());
    corpus("mcap", &[], std::slice::from_ref(&fixture));
    fuzz("mcap", &[fixture], cases(150), |b| {
        std::fs::write(&path, b).unwrap();
        let _ = read_inputs(&path, &topics);
    });
    let _ = std::fs::remove_file(path);
}

#[test]
fn policy_files_load_or_refuse() {
    let seeds = vec![
        std::fs::read("models/ddqn.onnx").unwrap(),
        std::fs::read("models/rainbow.onnx").unwrap(),
    ];
    corpus("onnx", &[], &seeds);
    fuzz("onnx", &seeds, cases(150), |b| {
        let _ = OnnxPolicy::from_bytes(b, "fuzzed.onnx");
    });
}

#[test]
fn text_inputs_parse_or_refuse() {
    let n = cases(1500);
    let model = Model::default();
    let state = serde_json::to_vec(&{
        let lp = mini_decision::decision::DecisionLoop::new(
            Model::default(),
            Box::new(OnnxPolicy::shipped().unwrap()),
            Default::default(),
            None,
        );
        lp.snapshot("x")
    })
    .unwrap();
    corpus("state_file", &[], std::slice::from_ref(&state));
    fuzz("state file", &[state], n, |b| {
        if let Ok(s) = serde_json::from_slice::<SavedState>(b) {
            let _ = s.validate();
        }
    });
    let yaml = |p: &str| std::fs::read(p).unwrap();
    corpus("config_yaml", &[0], &[yaml("config/model.yaml")]);
    corpus("config_yaml", &[1], &[yaml("config/sim.yaml")]);
    corpus("config_yaml", &[2], &[yaml("config/node.yaml")]);
    fuzz("model.yaml", &[yaml("config/model.yaml")], n, |b| {
        let _ = ModelConfig::from_yaml(&String::from_utf8_lossy(b), "fuzzed");
    });
    fuzz("sim.yaml", &[yaml("config/sim.yaml")], n, |b| {
        let _ = SimConfig::from_yaml(&String::from_utf8_lossy(b), "fuzzed", &model);
    });
    let dir = std::env::temp_dir().join(format!("mini-fuzz-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("node.yaml");
    fuzz("node.yaml", &[yaml("config/node.yaml")], n, |b| {
        std::fs::write(&file, b).unwrap();
        let _ = NodeConfig::load(std::slice::from_ref(&file), &[], "/mini_decision");
    });
    let args = b"--ros-args -r __node:=mini -r __ns:=/robot -p tick_period_s:=0.25 -r /mini/faces:=/camera/faces --params-file config/node.yaml -p x:=[1,2]".to_vec();
    corpus("ros_args", &[], std::slice::from_ref(&args));
    fuzz("--ros-args", &[args], n, |b| {
        let words: Vec<String> = String::from_utf8_lossy(b)
            .split(' ')
            .map(String::from)
            .collect();
        let (_, ros) = RosArgs::split(std::iter::once("mini-decision".to_string()).chain(words));
        if let Ok(r) = RosArgs::parse(&ros, "mini_decision") {
            let _ = NodeConfig::load(&r.params_files, &r.params, "/mini_decision");
        }
    });
    std::fs::remove_dir_all(dir).unwrap();
}

/// The requests of the node's services: parameters (decoded by
/// ros2-client) and the lifecycle's.
#[test]
fn service_requests_decode_or_refuse() {
    use mini_decision::ros::lifecycle::{self, ChangeStateRequest, Lifecycle, Transition};
    use ros2_client::rcl_interfaces as rcl;
    use ros2_client::{Parameter, ParameterValue};
    let set = rcl::SetParametersRequest {
        parameter: vec![
            Parameter {
                name: "policy_path".into(),
                value: ParameterValue::String("ddqn.onnx".into()),
            }
            .into(),
            Parameter {
                name: "tick_period_s".into(),
                value: ParameterValue::Double(0.25),
            }
            .into(),
        ],
    };
    let get = rcl::GetParametersRequest {
        names: vec!["policy_path".into(), "topics.faces".into()],
    };
    let change = ChangeStateRequest {
        transition: Transition {
            id: 0,
            label: "configure".into(),
        },
    };
    let seeds = vec![cdr::encode(&set), cdr::encode(&get), cdr::encode(&change)];
    corpus("cdr_requests", &[], &seeds);
    fuzz("requests", &seeds, cases(3000), |b| {
        let _ = cdr::decode::<rcl::SetParametersRequest>(b);
        let _ = cdr::decode::<rcl::GetParametersRequest>(b);
        if let Ok(r) = cdr::decode::<ChangeStateRequest>(b) {
            let _ = lifecycle::step(Lifecycle::Unconfigured, &r.transition);
        }
    });
}
