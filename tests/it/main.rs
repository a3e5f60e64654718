//! The integration tests, one binary: each module links the library, burn,
//! tract and the DDS stack once instead of once a file.
//!
//! `cargo test --release` runs the fast ones. The slow ones are `#[ignore]`d:
//! CI runs them all but CartPole's, `cargo test --release -- --ignored --skip
//! cartpole::` (`docs/testing.md`); the CartPole learning checks take hours
//! and are run by hand (`docs/cartpole.md`).

mod domains;
mod scratch;

mod bag;
mod behaviour_layer;
mod broken_layer;
mod cartpole;
mod cli;
mod commitment;
mod compare;
mod config;
mod crash;
mod decision;
mod env;
mod feedback;
mod fuzz;
mod gym_trajectory;
mod layers;
mod learn;
mod model;
mod msg_drift;
mod node_loopback;
mod onnx;
mod planner;
mod properties;
mod reward;
mod select;
mod soak;
mod sweep;
mod train_cli;

/// A PNG file's width, height and number of distinct colours (a blank or
/// one-colour image has one).
pub fn png_check(path: &std::path::Path) -> (u32, u32, usize) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let bytes = &buf[..info.buffer_size()];
    let px = info.color_type.samples();
    let colours: std::collections::HashSet<&[u8]> = bytes.chunks(px).collect();
    (info.width, info.height, colours.len())
}
