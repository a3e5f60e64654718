//! Saved-state files, as a restart reads and checks them.
#![no_main]
use libfuzzer_sys::fuzz_target;
use mini_decision::decision::SavedState;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = serde_json::from_slice::<SavedState>(data) {
        let _ = s.validate();
    }
});
