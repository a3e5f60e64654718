//! The node's saved state: restored at start, saved periodically and at
//! shutdown. A state that cannot be read is reported and the node starts
//! fresh; one that cannot be written is reported and the node goes on.

use crate::decision::{DecisionLoop, SavedState, StateFileError};
use ros2_client::log::LogLevel;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

pub fn restore(
    lp: &mut DecisionLoop,
    path: &Path,
    model_hash: &str,
    say: &impl Fn(LogLevel, &str),
) {
    match SavedState::load(path) {
        Ok(saved) => {
            if saved.model_config_sha256 != model_hash {
                say(
                    LogLevel::Warn,
                    &format!(
                        "state {} was saved under another model configuration; restoring it anyway",
                        path.display()
                    ),
                );
            }
            lp.restore(&saved);
            say(
                LogLevel::Info,
                &format!(
                    "restored state of tick {} from {}",
                    saved.tick,
                    path.display()
                ),
            );
        }
        // A first start has no state yet: nothing to act on.
        Err(StateFileError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            say(
                LogLevel::Info,
                &format!("no saved state at {}: fresh start", path.display()),
            );
        }
        Err(e) => say(LogLevel::Warn, &format!("{e}: fresh start")),
    }
}

/// Writes the saved state on a thread of its own, so that a save's two
/// fsyncs (under a millisecond here, far longer on a busy or slow disk) never
/// hold up a tick. A state queued while the writer is busy replaces any older
/// one still waiting: only the newest matters.
pub struct Saver {
    path: PathBuf,
    shared: Arc<Shared>,
    writer: Option<JoinHandle<()>>,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
}

#[derive(Default)]
struct Slot {
    next: Option<SavedState>,
    closing: bool,
    /// Why the last save failed, until the loop reports it.
    failed: Option<String>,
}

impl Saver {
    pub fn spawn(path: PathBuf) -> Self {
        let shared = Arc::new(Shared::default());
        let writer = std::thread::Builder::new()
            .name("state-saver".into())
            .spawn({
                let (shared, path) = (shared.clone(), path.clone());
                move || write_queued(&shared, &path)
            })
            .expect("spawning the state saver thread");
        Saver {
            path,
            shared,
            writer: Some(writer),
        }
    }

    /// Queues the loop's state now; returns at once.
    pub fn save(&self, lp: &DecisionLoop, model_hash: &str) {
        let state = lp.snapshot(model_hash);
        self.shared.slot.lock().expect("saver lock").next = Some(state);
        self.shared.wake.notify_one();
    }

    /// Why the last queued save failed, once.
    pub fn take_failure(&self) -> Option<String> {
        self.shared.slot.lock().expect("saver lock").failed.take()
    }

    /// Writes what is queued, stops the writer, then writes the loop's final
    /// state on this thread: when this returns, the file holds it.
    pub fn finish(mut self, lp: &DecisionLoop, model_hash: &str) -> Result<(), StateFileError> {
        self.shared.slot.lock().expect("saver lock").closing = true;
        self.shared.wake.notify_one();
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
        lp.snapshot(model_hash).save(&self.path)
    }
}

impl Drop for Saver {
    /// Without `finish` (a run that ends in an error), the writer still
    /// writes what is queued, then stops.
    fn drop(&mut self) {
        if let Ok(mut slot) = self.shared.slot.lock() {
            slot.closing = true;
        }
        self.shared.wake.notify_one();
    }
}

fn write_queued(shared: &Shared, path: &Path) {
    loop {
        let state = {
            let mut slot = shared.slot.lock().expect("saver lock");
            while slot.next.is_none() && !slot.closing {
                slot = shared.wake.wait(slot).expect("saver lock");
            }
            match slot.next.take() {
                Some(s) => s,
                None => return,
            }
        };
        if let Err(e) = state.save(path) {
            shared.slot.lock().expect("saver lock").failed = Some(e.to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Model, ModelConfig};
    use crate::policy::onnx::OnnxPolicy;

    fn a_loop() -> DecisionLoop {
        let policy = OnnxPolicy::shipped().unwrap();
        DecisionLoop::new(
            Model::new(ModelConfig::default()),
            Box::new(policy),
            Default::default(),
            None,
        )
    }

    fn fresh_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("mini-saver-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_final_state_is_on_disk_when_finish_returns() {
        let path = fresh_dir("final").join("state.json");
        let mut lp = a_loop();
        let saver = Saver::spawn(path.clone());
        for t in 0..50 {
            lp.tick(t * 500_000_000);
            saver.save(&lp, "hash");
        }
        lp.tick(50 * 500_000_000);
        saver.finish(&lp, "hash").unwrap();
        let saved = SavedState::load(&path).unwrap();
        assert_eq!(saved.tick, lp.tick_count());
        assert_eq!(saved.model_config_sha256, "hash");
        std::fs::remove_dir_all(path.parent().unwrap()).ok();
    }

    #[test]
    fn a_failed_save_is_reported_once() {
        // A file where the state's folder should be.
        let dir = fresh_dir("failed");
        let blocker = dir.join("not a folder");
        std::fs::write(&blocker, b"").unwrap();
        let path = blocker.join("state.json");
        let lp = a_loop();
        let saver = Saver::spawn(path);
        saver.save(&lp, "hash");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        let failure = loop {
            if let Some(f) = saver.take_failure() {
                break f;
            }
            assert!(std::time::Instant::now() < deadline, "no failure reported");
            std::thread::sleep(std::time::Duration::from_millis(5));
        };
        assert!(failure.contains("not a folder"), "{failure}");
        assert_eq!(saver.take_failure(), None);
        assert!(saver.finish(&lp, "hash").is_err());
        std::fs::remove_dir_all(dir).ok();
    }
}
