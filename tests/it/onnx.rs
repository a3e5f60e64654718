//! ONNX export and the policy runtime: tract runs what the trainer computes,
//! and every malformed file is refused with a clear reason.

use mini_decision::learn::algo::Algo;
use mini_decision::learn::hyper::Hyper;
use mini_decision::learn::nets::QNet;
use mini_decision::learn::ppo::PpoLearner;
use mini_decision::learn::sac::SacLearner;
use mini_decision::learn::task::MINI_SCALE;
use mini_decision::learn::value::ValueLearner;
use mini_decision::model::OBS_SIZE;
use mini_decision::policy::Policy as _;
use mini_decision::policy::export::{PolicyGraph, re_export};
use mini_decision::policy::onnx::{DEFAULT_POLICY, OnnxPolicy, probe_states};
use mini_decision::policy::re_export::spread_states;
use prost::Message;
use tract_onnx::pb;

fn learner(algo: Algo) -> ValueLearner {
    ValueLearner::new(&algo.preset().into_value().unwrap(), OBS_SIZE, 10, 3)
}

fn graph(l: &ValueLearner) -> PolicyGraph {
    l.network().to_graph(
        &[0.0; OBS_SIZE],
        &MINI_SCALE,
        l.support().map(|s| s.atoms.as_slice()),
    )
}

fn export(l: &ValueLearner) -> Vec<u8> {
    graph(l).to_onnx(&[
        ("algorithm", "test".into()),
        ("model_config_sha256", "x".into()),
    ])
}

/// Random states in the observation's ranges, and its corners.
fn states() -> Vec<[f32; OBS_SIZE]> {
    let mut out = spread_states(64, 11);
    out.push([0.0; OBS_SIZE]);
    out.push([
        100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 1.0, 1.0, 2.0, 3.0,
    ]);
    out
}

#[test]
fn tract_matches_the_trainer_for_every_head() {
    for algo in Algo::ALL {
        // The value-based heads; PPO's and SAC's actors are tested below.
        if algo.preset().into_value().is_none() {
            continue;
        }
        let l = learner(algo);
        let policy = OnnxPolicy::from_bytes(&export(&l), algo.name()).unwrap();
        let mut worst = 0.0f32;
        for s in states() {
            let normalised: Vec<f32> = s.iter().zip(MINI_SCALE).map(|(x, k)| x * k).collect();
            let want = l.q_values(&normalised);
            let got = policy.action_values(&s).unwrap();
            // 1e-5 relative: distributional values reach ~100, where
            // float32 rounding alone is ~1e-5.
            for (a, b) in want.iter().zip(got) {
                worst = worst.max((a - b).abs() / a.abs().max(1.0));
            }
        }
        assert!(worst < 1e-5, "{algo}: max relative difference {worst}");
        // The graph's batch is symbolic (contract: [N, 11]): run as a batch,
        // it agrees with the runtime's single-state plan.
        let flat: Vec<f32> = states().concat();
        let batch = run_batch(&export(&l), &flat);
        for (i, s) in states().iter().enumerate() {
            let one = policy.action_values(s).unwrap();
            for (a, b) in batch[i * 10..(i + 1) * 10].iter().zip(one) {
                assert!(
                    (a - b).abs() / a.abs().max(1.0) < 1e-5,
                    "{algo}: batch {a} vs single {b}"
                );
            }
        }
    }
}

/// Runs `[n, 11]` states through the file with tract, the batch left symbolic.
fn run_batch(bytes: &[u8], flat: &[f32]) -> Vec<f32> {
    use tract_onnx::prelude::*;
    let plan = tract_onnx::onnx()
        .model_for_read(&mut &bytes[..])
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap();
    let input = Tensor::from_shape(&[flat.len() / OBS_SIZE, OBS_SIZE], flat).unwrap();
    let out = plan.run(tvec!(input.into())).unwrap();
    out[0]
        .to_plain_array_view::<f32>()
        .unwrap()
        .iter()
        .copied()
        .collect()
}

fn op_types(bytes: &[u8]) -> Vec<String> {
    let m = pb::ModelProto::decode(bytes).unwrap();
    m.graph
        .unwrap()
        .node
        .into_iter()
        .map(|n| n.op_type)
        .collect()
}

/// The largest absolute difference between two policies' action values on
/// the random states and the probe states.
fn largest_difference(a: &OnnxPolicy, b: &OnnxPolicy) -> f32 {
    let probes = probe_states().into_iter().map(|(_, s)| s);
    states()
        .into_iter()
        .chain(probes)
        .flat_map(|s| {
            let (x, y) = (a.action_values(&s).unwrap(), b.action_values(&s).unwrap());
            (0..10).map(move |k| (x[k] - y[k]).abs())
        })
        .fold(0.0, f32::max)
}

#[test]
fn the_folded_export_computes_what_the_graph_says_for_every_head() {
    for algo in Algo::ALL {
        if algo.preset().into_value().is_none() {
            continue;
        }
        let mut g = graph(&learner(algo));
        // A shift too, so that its fold into the bias is exercised.
        g.shift = (0..OBS_SIZE).map(|i| i as f32 * 3.0).collect();
        let meta = [("model_config_sha256", "x".to_string())];
        let (folded, unfolded) = (g.to_onnx(&meta), g.to_onnx_unfolded(&meta));
        let ops = op_types(&folded);
        for gone in ["Sub", "Mul", "ReduceMean", "Add"] {
            assert!(!ops.iter().any(|o| o == gone), "{algo}: {gone} in {ops:?}");
        }
        let gemms = ops.iter().filter(|o| *o == "Gemm").count();
        assert_eq!(gemms, g.trunk.len() + 1, "{algo}: {ops:?}");
        let worst = largest_difference(
            &OnnxPolicy::from_bytes(&folded, "folded").unwrap(),
            &OnnxPolicy::from_bytes(&unfolded, "unfolded").unwrap(),
        );
        assert!(worst < 1e-4, "{algo}: folded differs by {worst}");
    }
}

/// The shipped Rainbow policy is today's export, folded (docs/results/policy-history.md:
/// `policy re-export` of the file first trained): exporting it again
/// changes nothing, metadata included, and its unfolded graph gives the
/// same action values.
#[test]
fn the_shipped_policy_is_the_folded_export() {
    let g = PolicyGraph::from_onnx(DEFAULT_POLICY).expect("an exporter's file");
    assert!(g.support.is_some() && g.trunk.len() == 4 && g.mask.is_some());
    // Folded: no normalisation or dueling operators (the mask's own
    // operators come after the values).
    let model = pb::ModelProto::decode(DEFAULT_POLICY).unwrap();
    for n in &model.graph.unwrap().node {
        for gone in ["norm.", "advantage.", "value.", "dueling."] {
            assert!(!n.name.starts_with(gone), "{} ({})", n.name, n.op_type);
        }
    }
    assert!(re_export(DEFAULT_POLICY).unwrap() == DEFAULT_POLICY);
    let worst = largest_difference(
        &OnnxPolicy::shipped().unwrap(),
        &OnnxPolicy::from_bytes(&g.to_onnx_unfolded(&[]), "unfolded").unwrap(),
    );
    assert!(worst < 1e-4, "unfolded differs by {worst}");
    // A folded file reads back as the folded graph.
    assert_eq!(PolicyGraph::from_onnx(&g.to_onnx(&[])).unwrap(), g.folded());
    // Only an exporter's files are re-exported.
    assert!(re_export(b"not onnx").is_none());
}

/// Re-exporting an unfolded file keeps its metadata and its action values.
#[test]
fn re_export_of_an_unfolded_file_keeps_metadata_and_values() {
    let mut g = graph(&learner(Algo::DuelDdqn));
    g.shift = (0..OBS_SIZE).map(|i| i as f32).collect();
    let meta = [
        ("algorithm", "duelddqn".to_string()),
        ("seed", "7".to_string()),
    ];
    let unfolded = g.to_onnx_unfolded(&meta);
    let again = re_export(&unfolded).unwrap();
    assert!(again == g.to_onnx(&meta));
    let (a, b) = (
        OnnxPolicy::from_bytes(&unfolded, "unfolded").unwrap(),
        OnnxPolicy::from_bytes(&again, "re-exported").unwrap(),
    );
    assert_eq!(a.metadata(), b.metadata());
    assert_eq!(b.metadata()["mini_decision.seed"], "7");
    assert!(largest_difference(&a, &b) < 1e-4);
}

#[test]
fn tract_matches_the_actors_of_ppo_and_sac() {
    let ppo = match Algo::Ppo.preset() {
        Hyper::Ppo(h) => PpoLearner::new(&h, OBS_SIZE, 10, 4),
        _ => unreachable!(),
    };
    let sac = match Algo::Sac.preset() {
        Hyper::Sac(h) => SacLearner::new(&h, OBS_SIZE, 10, 4),
        _ => unreachable!(),
    };
    type Logits<'a> = &'a dyn Fn(&[f32]) -> Vec<f32>;
    let actors: [(&str, &QNet, Logits); 2] = [
        ("ppo", ppo.network(), &|o| ppo.logits(o)),
        ("sac", sac.network(), &|o| sac.logits(o)),
    ];
    for (name, net, logits) in actors {
        let bytes = net.to_graph(&[0.0; OBS_SIZE], &MINI_SCALE, None).to_onnx(&[
            ("algorithm", name.into()),
            ("model_config_sha256", "x".into()),
        ]);
        let policy = OnnxPolicy::from_bytes(&bytes, name).unwrap();
        for s in states() {
            let normalised: Vec<f32> = s.iter().zip(MINI_SCALE).map(|(x, k)| x * k).collect();
            let want = logits(&normalised);
            let got = policy.action_values(&s).unwrap();
            for (a, b) in want.iter().zip(got) {
                assert!((a - b).abs() < 1e-5, "{name}: logit {a} vs {b}");
            }
        }
    }
}

#[test]
fn metadata_and_id_are_read_back() {
    let policy = OnnxPolicy::from_bytes(&export(&learner(Algo::Dqn)), "m.onnx").unwrap();
    assert_eq!(
        policy.metadata()["mini_decision.contract"],
        "state11-action10/v1"
    );
    assert_eq!(policy.metadata()["mini_decision.algorithm"], "test");
    assert_eq!(policy.id().len(), 12);
    let model = mini_decision::model::Model::default();
    assert!(
        policy
            .model_mismatch(&model)
            .unwrap()
            .contains("trained against model configuration x")
    );
}

/// Loads `bytes` and checks that the refusal names the file and gives
/// `needle`, the text the runtime writes for that reason: a refusal for
/// any other reason fails the test.
fn refused(bytes: &[u8], needle: &str) {
    assert!(!needle.is_empty(), "an empty needle matches any refusal");
    let e = OnnxPolicy::from_bytes(bytes, "bad.onnx")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.onnx") && e.contains(needle),
        "`{needle}` not in: {e}"
    );
}

fn edit(bytes: &[u8], f: impl FnOnce(&mut pb::ModelProto)) -> Vec<u8> {
    let mut m = pb::ModelProto::decode(bytes).unwrap();
    f(&mut m);
    m.encode_to_vec()
}

#[test]
fn malformed_policies_are_refused_with_the_reason() {
    let good = export(&learner(Algo::C51));
    refused(&[], "the file is empty");
    refused(b"definitely not protobuf \xff\xff\xff", "not an ONNX model");
    // Cut short: the graph field ends early.
    refused(
        &good[..good.len() / 2],
        "not an ONNX model (failed to decode Protobuf message: ModelProto.graph: buffer underflow)",
    );
    refused(
        &edit(&good, |m| m.metadata_props.clear()),
        "no mini_decision.contract metadata: not a mini-decision policy (state11-action10/v1)",
    );
    refused(
        &edit(&good, |m| {
            m.metadata_props[0].value = "state11-action10/v2".into()
        }),
        "contract \"state11-action10/v2\", this program runs \"state11-action10/v1\"",
    );
    refused(
        &edit(&good, |m| m.graph.as_mut().unwrap().output.clear()),
        "needs exactly one output (action_values), found 0",
    );
    // A policy trained to hold its decisions says how long, one trained to
    // commit what switching costs; nonsense is refused.
    let with = |key: &str, v: &str| {
        let (key, v) = (format!("mini_decision.{key}"), v.to_string());
        edit(&good, move |m| {
            m.metadata_props
                .push(pb::StringStringEntryProto { key, value: v })
        })
    };
    for bad in ["0", "-3", "6.5", "1000"] {
        refused(&with("hold_steps", bad), "mini_decision.hold_steps is");
    }
    for bad in ["-0.5", "NaN", "inf", "1e9", "cheap"] {
        refused(&with("switch_cost", bad), "mini_decision.switch_cost is");
    }
    let held = OnnxPolicy::from_bytes(&with("hold_steps", "6"), "held.onnx").unwrap();
    assert_eq!(held.hold_steps(), 6);
    let committed = OnnxPolicy::from_bytes(&with("switch_cost", "1.5"), "c.onnx").unwrap();
    assert_eq!(committed.switch_cost(), 1.5);
    let plain = OnnxPolicy::from_bytes(&good, "g.onnx").unwrap();
    assert_eq!((plain.hold_steps(), plain.switch_cost()), (1, 0.0));
    refused(
        &edit(&good, |m| {
            m.graph.as_mut().unwrap().output[0].name = "q".into()
        }),
        "output: expected \"action_values\", found \"q\"",
    );
    refused(
        &edit(&good, |m| {
            m.graph.as_mut().unwrap().input[0].name = "obs".into()
        }),
        "input: expected \"state\", found \"obs\"",
    );
    // A policy for 12 inputs.
    let l = learner(Algo::Dqn);
    let mut g = graph(&l);
    g.shift.push(0.0);
    g.scale.push(1.0);
    refused(
        &g.to_onnx(&[]),
        "input: state must have shape [N, 11], found [?, 12]",
    );
    // A graph that produces NaN: the head's bias poisoned.
    let mut g = graph(&l);
    let mini_decision::policy::export::Head::Plain(head) = &mut g.head else {
        panic!("DQN has a plain head")
    };
    head.b[0] = f32::NAN;
    refused(
        &g.to_onnx(&[]),
        "probe state \"ideal\" gives non-finite action values",
    );
}

/// PyTorch's exporter (2.x, `dynamo=True`) records intermediate shapes with
/// its symbolic batch; such a file must load and compute the same values.
#[test]
fn symbolic_intermediate_shapes_as_pytorch_writes_them_are_accepted() {
    // Unfolded, so that the normalisation's outputs (11 wide, like the
    // input) are there to be hinted.
    let good = graph(&learner(Algo::Dqn)).to_onnx_unfolded(&[
        ("algorithm", "test".into()),
        ("model_config_sha256", "x".into()),
    ]);
    let hinted = edit(&good, |m| {
        let g = m.graph.as_mut().unwrap();
        let mut hint = g.input[0].clone();
        for name in ["norm.centred", "norm.out"] {
            hint.name = name.into();
            g.value_info.push(hint.clone());
        }
    });
    let dim = |v: &pb::ValueInfoProto| {
        let Some(pb::type_proto::Value::TensorType(t)) = &v.r#type.as_ref().unwrap().value else {
            panic!("a tensor")
        };
        t.shape.as_ref().unwrap().dim[0].value.clone()
    };
    let m = pb::ModelProto::decode(hinted.as_slice()).unwrap();
    assert_eq!(
        dim(&m.graph.as_ref().unwrap().value_info[0]),
        Some(pb::tensor_shape_proto::dimension::Value::DimParam(
            "N".into()
        ))
    );
    let a = OnnxPolicy::from_bytes(&good, "a.onnx").unwrap();
    let b = OnnxPolicy::from_bytes(&hinted, "b.onnx").unwrap();
    for s in states() {
        assert_eq!(a.action_values(&s).unwrap(), b.action_values(&s).unwrap());
    }
}

#[test]
fn a_missing_file_names_the_path() {
    let e = OnnxPolicy::load(std::path::Path::new("/nonexistent/p.onnx"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/p.onnx") && e.contains("cannot read"),
        "{e}"
    );
}

/// A byte-flipped ddqn.onnx (tests/it/fuzz.rs, onnx case 5998) on which
/// tract-onnx 0.23 panics ("no entry found for key"): refused like any
/// other bad file, so a swap to it leaves the node's policy in place.
#[test]
fn a_graph_that_makes_tract_panic_is_refused() {
    let bytes = std::fs::read("tests/data/tract-panic.onnx").unwrap();
    let err = OnnxPolicy::from_bytes(&bytes, "tract-panic.onnx").expect_err("refused");
    assert!(
        err.to_string()
            .starts_with("policy tract-panic.onnx: tract could not build the graph"),
        "{err}"
    );
}

/// A masked export lowers exactly the actions the mask refuses by the
/// penalty, so the file's argmax is the masked greedy action in any runtime;
/// the mask reads back and survives a re-export.
#[test]
fn a_masked_export_lowers_the_refused_actions_inside_the_graph() {
    use mini_decision::model::Model;
    use mini_decision::policy::mask::{ActionMask, PENALTY};
    let mask = ActionMask::of_model(&Model::new(Default::default()));
    let plain = graph(&learner(Algo::Rainbow));
    let mut masked = plain.clone();
    masked.mask = Some(mask.clone());
    let bytes = masked.to_onnx(&[]);
    let (p, m) = (
        OnnxPolicy::from_bytes(&plain.to_onnx(&[]), "plain").unwrap(),
        OnnxPolicy::from_bytes(&bytes, "masked").unwrap(),
    );
    let mut refused = 0;
    for s in states() {
        let (v, w) = (p.action_values(&s).unwrap(), m.action_values(&s).unwrap());
        let allowed = mask.allowed(&s);
        for a in 0..10 {
            let lowered = if allowed[a] { 0.0 } else { PENALTY };
            refused += usize::from(!allowed[a]);
            assert!((v[a] - lowered - w[a]).abs() < 0.1, "{s:?} action {a}");
        }
        assert_eq!(
            mini_decision::policy::greedy(&w),
            mask.greedy(&s, &v),
            "{s:?}"
        );
    }
    assert!(refused > 0, "the states exercise the mask");
    assert_eq!(PolicyGraph::from_onnx(&bytes).unwrap().mask, Some(mask));
    assert!(re_export(&bytes).unwrap() == bytes);
}

/// The shipped policy wastes at most 1% of its greedy actions over states
/// spread across the whole observation space (models/README.md).
#[test]
fn the_shipped_policy_wastes_no_action_anywhere() {
    use mini_decision::eval::sense::judge;
    use mini_decision::model::Model;
    let model = Model::new(Default::default());
    let sense = judge(&mut OnnxPolicy::shipped().unwrap(), &model, 10_000);
    assert!(sense.wasted_percent <= 1.0, "{}", sense.wasted_percent);
    // The article-reward policy it replaced did not (issue of record:
    // 11.7% wasted, `play_with_user` with nobody there).
    let article = OnnxPolicy::load(std::path::Path::new("models/rainbow-article.onnx")).unwrap();
    let old = judge(&mut { article }, &model, 10_000);
    assert!(old.wasted_percent > 10.0, "{}", old.wasted_percent);
}

/// The expected action on every probe state (models/README.md). The run
/// chose its checkpoint partly on them, so this guards the file shipped,
/// not the learner.
#[test]
fn the_shipped_policy_gives_the_expected_action_on_every_probe() {
    use mini_decision::eval::sense::judge;
    use mini_decision::model::Model;
    let model = Model::new(Default::default());
    let sense = judge(&mut OnnxPolicy::shipped().unwrap(), &model, 100);
    assert_eq!(sense.unexpected(), 0, "{:?}", sense.probes);
}
