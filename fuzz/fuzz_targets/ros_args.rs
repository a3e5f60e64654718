//! `--ros-args` command lines, and the parameters they name.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mini_decision::ros::args::RosArgs;
use mini_decision::ros::params::NodeConfig;

fuzz_target!(|data: &[u8]| {
    let words: Vec<String> = String::from_utf8_lossy(data)
        .split(' ')
        .map(String::from)
        .collect();
    let (_, ros) = RosArgs::split(std::iter::once("mini-decision".to_string()).chain(words));
    if let Ok(r) = RosArgs::parse(&ros, "mini_decision") {
        let _ = NodeConfig::load(&r.params_files, &r.params, "/mini_decision");
    }
});
