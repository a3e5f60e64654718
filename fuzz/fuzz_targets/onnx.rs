//! Policy files (ONNX), as a swap or `--policy` loads and validates them.
//!
//! The loader runs tract's graph building under `catch_unwind` (a panic in
//! tract on a malformed graph becomes a refusal of the file, as it does in
//! the node): a panic caught there is no crash, so the abort-on-any-panic
//! hook of libFuzzer is replaced by a silent one. A panic that escapes the
//! loader still ends the run (libfuzzer-sys aborts on it).
#![no_main]
use libfuzzer_sys::fuzz_target;
use mini_decision::policy::onnx::OnnxPolicy;

fuzz_target!(
    init: std::panic::set_hook(Box::new(|_| {})),
    |data: &[u8]| {
        let _ = OnnxPolicy::from_bytes(data, "fuzzed.onnx");
    }
);
