//! The black-box recorder: every input message as the node received it and
//! every output, in MCAP files rotated by size and age, flushed every second
//! so that a crash loses at most the last second. A recording replays to the
//! live node's decisions: its `DecisionState` messages give replay the tick
//! times, and each file starts with the decision state it continues from
//! (the node's saved state, restored at start, or the state at a rotation;
//! with the inputs' memory). Files rotate only between ticks, right after
//! the state is taken, so each file replays exactly on its own.

use super::{BagError, BagWriter, InputTopics, start_state_topic};
use crate::decision::persist::SavedState;
use crate::msg::StringMsg;
use crate::msg::Topics;
use serde::Serialize;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct RecorderConfig {
    pub dir: PathBuf,
    /// Start a new file past this many bytes of messages.
    pub max_bytes: u64,
    /// ...or past this age.
    pub max_age: Duration,
}

pub struct Recorder {
    cfg: RecorderConfig,
    topics: Topics,
    out: Option<BagWriter<BufWriter<std::fs::File>>>,
    opened: Instant,
    bytes: u64,
    last_flush: Instant,
    part: u32,
    /// The state the next file starts from (serialised only when a file
    /// opens, not on every tick).
    start: SavedState,
    /// Files finished so far, and the one being written.
    pub files: Vec<PathBuf>,
}

impl Recorder {
    /// Starts recording from `start`, the loop's state now.
    pub fn new(cfg: RecorderConfig, topics: Topics, start: &SavedState) -> Result<Self, BagError> {
        std::fs::create_dir_all(&cfg.dir).map_err(|e| BagError::Io {
            path: cfg.dir.clone(),
            problem: e.to_string(),
        })?;
        let mut r = Recorder {
            cfg,
            // Relative names are recorded as in the root namespace.
            topics: topics.absolute(),
            out: None,
            opened: Instant::now(),
            bytes: 0,
            last_flush: Instant::now(),
            part: 0,
            start: start.clone(),
            files: Vec::new(),
        };
        r.open()?;
        Ok(r)
    }

    fn open(&mut self) -> Result<(), BagError> {
        let stamp = crate::clock::wall_ns() / 1_000_000;
        let path = self
            .cfg
            .dir
            .join(format!("mini_decision_{stamp}_{:04}.mcap", self.part));
        self.part += 1;
        let mut w = BagWriter::create(&path)?;
        w.declare_inputs(&InputTopics::from(&self.topics))?;
        w.declare_behaviour(&self.topics.behaviour)?;
        w.declare_outputs(&self.topics.action, &self.topics.state)?;
        w.declare_start(&self.topics.state)?;
        let now = crate::clock::wall_ns();
        let start = StringMsg {
            data: serde_json::to_string(&self.start).expect("a saved state serialises"),
        };
        w.write(&start_state_topic(&self.topics.state), now, now, &start)?;
        self.out = Some(w);
        self.files.push(path);
        self.opened = Instant::now();
        self.bytes = 0;
        Ok(())
    }

    /// The loop's state after a tick: where the next file starts. Also the
    /// one place a file rotates (past its size or age), so that every file
    /// begins at a tick boundary with the state of that tick.
    pub fn set_state(&mut self, state: SavedState) -> Result<(), BagError> {
        self.start = state;
        if self.bytes >= self.cfg.max_bytes || self.opened.elapsed() >= self.cfg.max_age {
            self.rotate()?;
        }
        Ok(())
    }

    /// A new file from `state` now, whatever the current one's size or
    /// age: the loop's configuration changed in a way that its state file
    /// carries (the behaviours unavailable by the deployment's word).
    pub fn restart_from(&mut self, state: SavedState) -> Result<(), BagError> {
        self.start = state;
        self.rotate()
    }

    /// Records one message on `topic` (received, or published, at `log_ns`).
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        log_ns: i64,
        stamp_ns: i64,
        m: &T,
    ) -> Result<(), BagError> {
        if let Some(w) = self.out.as_mut() {
            w.write(topic, log_ns, stamp_ns, m)?;
            self.bytes += 64; // a floor per message; the chunk sizes are the truth
        }
        if self.last_flush.elapsed() >= Duration::from_secs(1) {
            self.flush()?;
        }
        Ok(())
    }

    /// Ends the current chunk and hands it to the OS.
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.last_flush = Instant::now();
        if let Some(w) = self.out.as_mut() {
            w.flush()?;
            if let Some(path) = self.files.last() {
                self.bytes = std::fs::metadata(path).map_or(self.bytes, |m| m.len());
            }
        }
        Ok(())
    }

    fn rotate(&mut self) -> Result<(), BagError> {
        if let Some(w) = self.out.take() {
            w.finish()?;
        }
        self.open()
    }

    /// Finishes the current file (summary and footer).
    pub fn finish(mut self) -> Result<Vec<PathBuf>, BagError> {
        if let Some(w) = self.out.take() {
            w.finish()?;
        }
        Ok(self.files)
    }
}
