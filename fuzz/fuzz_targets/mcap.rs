//! MCAP bags (and so rosbag2 directories, whose .mcap file is read) as
//! `replay` reads them.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mini_decision::bag::{InputTopics, read_inputs};
use mini_decision::msg::Topics;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    static FILE: OnceLock<std::path::PathBuf> = OnceLock::new();
    let file = FILE.get_or_init(|| {
        std::env::temp_dir().join(format!("mini-fuzz-{}.mcap", std::process::id()))
    });
    std::fs::write(file, data).unwrap();
    let _ = read_inputs(file, &InputTopics::from(&Topics::default()));
});
