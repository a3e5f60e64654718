//! The YAML configuration: model tables, simulated world, ROS parameters files
//! (the first byte picks which).
#![no_main]
use libfuzzer_sys::fuzz_target;
use mini_decision::model::{Model, ModelConfig};
use mini_decision::ros::params::NodeConfig;
use mini_decision::world::SimConfig;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    let text = String::from_utf8_lossy(rest);
    match which % 3 {
        0 => {
            let _ = ModelConfig::from_yaml(&text, "fuzzed");
        }
        1 => {
            let _ = SimConfig::from_yaml(&text, "fuzzed", &Model::default());
        }
        _ => {
            static FILE: OnceLock<std::path::PathBuf> = OnceLock::new();
            let file = FILE.get_or_init(|| {
                std::env::temp_dir().join(format!("mini-fuzz-{}.yaml", std::process::id()))
            });
            std::fs::write(file, rest).unwrap();
            let _ = NodeConfig::load(std::slice::from_ref(file), &[], "/mini_decision");
        }
    }
});
