//! The CDR of every message type the node subscribes to, and of the
//! behaviour reports that recordings hold (the first byte picks the type:
//! faces, light, touch, agenda, clock, report).
#![no_main]
use libfuzzer_sys::fuzz_target;
use mini_decision::msg::{self, cdr};

fuzz_target!(|data: &[u8]| {
    let Some((&which, b)) = data.split_first() else {
        return;
    };
    match which % 6 {
        0 => drop(cdr::decode::<msg::Detection2DArray>(b)),
        1 => drop(cdr::decode::<msg::Illuminance>(b)),
        2 => drop(cdr::decode::<msg::Touch>(b)),
        3 => drop(cdr::decode::<msg::AgendaEvent>(b)),
        4 => drop(cdr::decode::<msg::Clock>(b)),
        _ => drop(cdr::decode::<msg::BehaviourReport>(b)),
    }
});
