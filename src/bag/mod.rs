//! ROS 2 bags in MCAP, as `ros2 bag record -s mcap` lays them out: profile
//! `ros2`, `ros2msg` schemas (the `.msg` text with its dependencies), `cdr`
//! messages, chunked and compressed, with a summary section and message
//! indexes. Reading accepts a bare `.mcap` file or a rosbag2 directory.

pub mod background;
pub mod recorder;
pub mod replay;
pub mod synth;

use crate::decision::Input;
use crate::decision::persist::SavedState;
use crate::msg::{self, cdr, schema};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {problem}")]
    Io { path: PathBuf, problem: String },
    #[error("{path}: {problem}")]
    Format { path: PathBuf, problem: String },
}

const FACES: &str = "vision_msgs/msg/Detection2DArray";
const LIGHT: &str = "sensor_msgs/msg/Illuminance";
const TOUCH: &str = "mini_decision_msgs/msg/Touch";
const AGENDA: &str = "mini_decision_msgs/msg/AgendaEvent";
const ACTION: &str = "mini_decision_msgs/msg/ActionCommand";
const STATE: &str = "mini_decision_msgs/msg/DecisionState";
const BEHAVIOUR: &str = "mini_decision_msgs/msg/BehaviourReport";
const START: &str = "std_msgs/msg/String";

/// Where a recording keeps the decision state its file starts from: a
/// node restored from a saved state, or one recording past a rotation,
/// does not start from scratch, and replay must not either.
pub fn start_state_topic(state_topic: &str) -> String {
    format!("{state_topic}/start")
}

/// QoS metadata as rosbag2 stores it (numeric enums, which Humble and Jazzy
/// both parse): reliable or best effort, volatile or transient local.
pub fn offered_qos(reliable: bool, transient_local: bool) -> String {
    format!(
        "- history: 1\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n",
        if transient_local { 1 } else { 10 },
        if reliable { 1 } else { 2 },
        if transient_local { 1 } else { 2 },
    )
}

/// Writes a ROS 2 MCAP bag.
pub struct BagWriter<W: Write + Seek> {
    out: mcap::Writer<W>,
    channels: BTreeMap<String, u16>,
    path: PathBuf,
    /// A second handle on the file, to fsync what each flush handed over.
    sync: Option<std::fs::File>,
}

impl BagWriter<BufWriter<std::fs::File>> {
    /// Creates the file, and fsyncs its folder so that the new name
    /// survives a power loss; each [`Self::flush`] then fsyncs the data.
    pub fn create(path: &Path) -> Result<Self, BagError> {
        let io = |e: std::io::Error| BagError::Io {
            path: path.to_path_buf(),
            problem: e.to_string(),
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let sync = file.try_clone().map_err(io)?;
        crate::files::sync_parent(path).map_err(io)?;
        let mut w = Self::new(BufWriter::new(file), path)?;
        w.sync = Some(sync);
        Ok(w)
    }
}

impl<W: Write + Seek> BagWriter<W> {
    pub fn new(w: W, path: &Path) -> Result<Self, BagError> {
        let out = mcap::WriteOptions::new()
            .profile("ros2")
            .library("mini-decision")
            .compression(Some(mcap::Compression::Zstd))
            .create(w)
            .map_err(|e| BagError::Io {
                path: path.to_path_buf(),
                problem: e.to_string(),
            })?;
        Ok(BagWriter {
            out,
            channels: BTreeMap::new(),
            sync: None,
            path: path.to_path_buf(),
        })
    }

    fn fail(&self, e: impl std::fmt::Display) -> BagError {
        BagError::Io {
            path: self.path.clone(),
            problem: e.to_string(),
        }
    }

    /// Declares `topic` of type `pkg/msg/Type`.
    pub fn channel(&mut self, topic: &str, ty: &str, qos: &str) -> Result<(), BagError> {
        let text = schema::rosbag2_schema(ty).map_err(|e| self.fail(e))?;
        let sid = self
            .out
            .add_schema(ty, "ros2msg", text.as_bytes())
            .map_err(|e| self.fail(e))?;
        let meta = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos.to_string()),
            ("topic_type_hash".to_string(), String::new()),
        ]);
        let cid = self
            .out
            .add_channel(sid, topic, "cdr", &meta)
            .map_err(|e| self.fail(e))?;
        self.channels.insert(topic.to_string(), cid);
        Ok(())
    }

    /// Declares the node's four input topics, with the QoS their drivers
    /// offer (sensors best effort; touch and agenda events reliable, as the
    /// node subscribes to them: `ros2 bag play` offers what is written
    /// here, and a best-effort touch would not reach the node).
    pub fn declare_inputs(&mut self, t: &InputTopics) -> Result<(), BagError> {
        let sensor = offered_qos(false, false);
        self.channel(&t.faces, FACES, &sensor)?;
        self.channel(&t.light, LIGHT, &sensor)?;
        self.channel(&t.touch, TOUCH, &offered_qos(true, false))?;
        self.channel(&t.agenda, AGENDA, &offered_qos(true, false))
    }

    /// Declares the behaviour layer's reports, as the node credited them
    /// (a recording of a node with a behaviour action).
    pub fn declare_behaviour(&mut self, topic: &str) -> Result<(), BagError> {
        self.channel(topic, BEHAVIOUR, &offered_qos(true, false))
    }

    /// Declares the node's two output topics, with the QoS it offers.
    pub fn declare_outputs(&mut self, action: &str, state: &str) -> Result<(), BagError> {
        self.channel(action, ACTION, &offered_qos(true, true))?;
        self.channel(state, STATE, &offered_qos(true, false))
    }

    /// The start-state channel of a recording (transient local: it is the
    /// file's one message there).
    pub fn declare_start(&mut self, state_topic: &str) -> Result<(), BagError> {
        self.channel(
            &start_state_topic(state_topic),
            START,
            &offered_qos(true, true),
        )
    }

    /// Writes one message (receive time `log_ns`, source time `publish_ns`).
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        log_ns: i64,
        publish_ns: i64,
        m: &T,
    ) -> Result<(), BagError> {
        let channel_id = self.channel_id(topic)?;
        self.write_cdr(channel_id, log_ns, publish_ns, &cdr::encode(m))
    }

    fn channel_id(&self, topic: &str) -> Result<u16, BagError> {
        channel_id(&self.channels, topic, &self.path)
    }

    /// Writes a message already CDR-encoded.
    fn write_cdr(
        &mut self,
        channel_id: u16,
        log_ns: i64,
        publish_ns: i64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: 0,
            log_time: log_ns.max(0) as u64,
            publish_time: publish_ns.max(0) as u64,
        };
        self.out
            .write_to_known_channel(&header, data)
            .map_err(|e| self.fail(e))
    }

    /// Flushes the chunk under way to the file (a crash loses at most what
    /// came after).
    pub fn flush(&mut self) -> Result<(), BagError> {
        self.out.flush().map_err(|e| self.fail(e))?;
        if let Some(f) = &self.sync {
            f.sync_data().map_err(|e| BagError::Io {
                path: self.path.clone(),
                problem: format!("fsync: {e}"),
            })?;
        }
        Ok(())
    }

    /// Writes the `rosbag2` metadata record, the summary and the footer.
    pub fn finish(mut self) -> Result<(), BagError> {
        let meta = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("ROS_DISTRO".to_string(), ROS_DISTRO.to_string())]),
        };
        self.out.write_metadata(&meta).map_err(|e| self.fail(e))?;
        self.out.finish().map_err(|e| self.fail(e))?;
        Ok(())
    }
}

/// The id of a declared topic's channel in the bag at `path`.
fn channel_id(channels: &BTreeMap<String, u16>, topic: &str, path: &Path) -> Result<u16, BagError> {
    channels.get(topic).copied().ok_or_else(|| BagError::Io {
        path: path.to_path_buf(),
        problem: format!("topic {topic} was not declared"),
    })
}

/// Input topic names and their types.
#[derive(Clone, Debug)]
pub struct InputTopics {
    pub faces: String,
    pub light: String,
    pub touch: String,
    pub agenda: String,
    /// The behaviour layer's reports (recordings of a node with a behaviour
    /// action).
    pub behaviour: String,
    /// The node's state topic: in a recording, its messages mark the ticks.
    pub state: String,
}

impl From<&crate::msg::Topics> for InputTopics {
    /// Relative names are taken in the root namespace.
    fn from(t: &crate::msg::Topics) -> Self {
        let t = t.absolute();
        InputTopics {
            faces: t.faces.clone(),
            light: t.light.clone(),
            touch: t.touch.clone(),
            agenda: t.agenda.clone(),
            behaviour: t.behaviour.clone(),
            state: t.state.clone(),
        }
    }
}

/// One input message read from a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct BagInput {
    pub log_ns: i64,
    /// `None` when the bytes did not decode (counted like a bad message
    /// on the wire).
    pub input: Option<Input>,
}

/// What was read from a bag.
#[derive(Clone, Debug, Default)]
pub struct BagInputs {
    /// In receive-time order.
    pub messages: Vec<BagInput>,
    /// Set when the file ended early (a power cut): the messages before it.
    pub truncated: Option<String>,
    /// Tick times recorded by the node (its `DecisionState` messages), in
    /// order; empty for a bag of inputs only.
    pub tick_times: Vec<i64>,
    /// Whether the live node fell back to the heuristic at each of those
    /// ticks (its `DecisionState.fallback`).
    pub tick_fallbacks: Vec<bool>,
    /// The state a recording's file starts from (its first start-state
    /// message); none for a bag of inputs only.
    pub start_state: Option<SavedState>,
}

/// The `.mcap` file of `path`: the file itself, or the first `.mcap` in a
/// rosbag2 directory.
pub fn mcap_file(path: &Path) -> Result<PathBuf, BagError> {
    if !path.is_dir() {
        return Ok(path.to_path_buf());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| BagError::Io {
            path: path.to_path_buf(),
            problem: e.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    files.into_iter().next().ok_or_else(|| BagError::Format {
        path: path.to_path_buf(),
        problem: "a directory without an .mcap file".into(),
    })
}

fn decode_input(ty: &str, data: &[u8]) -> Option<Input> {
    match ty {
        FACES => cdr::decode(data).ok().map(Input::Faces),
        LIGHT => cdr::decode(data).ok().map(Input::Light),
        TOUCH => cdr::decode::<msg::Touch>(data).ok().map(Input::Touch),
        AGENDA => cdr::decode(data).ok().map(Input::Agenda),
        BEHAVIOUR => cdr::decode(data).ok().map(Input::Behaviour),
        _ => None,
    }
}

fn decode_start(data: &[u8]) -> Result<SavedState, String> {
    let text: msg::StringMsg = cdr::decode(data).map_err(|e| e.to_string())?;
    let saved: SavedState = serde_json::from_str(&text.data).map_err(|e| e.to_string())?;
    saved.validate().map_err(|e| e.to_string())?;
    Ok(saved)
}

/// The messages of an MCAP file in file order, every length read from the
/// file bounded before anything is allocated for it: a record or chunk may
/// not claim more than [`RECORD_LIMIT`] (mcap's own `MessageStream` trusts a
/// chunk's uncompressed size, and a few changed bytes made it try to allocate
/// 7.5e17 bytes).
fn bounded_messages(
    bytes: &[u8],
) -> impl Iterator<Item = mcap::McapResult<mcap::Message<'static>>> {
    use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
    let mut reader = MessageReader::new_with_options(
        LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT),
    );
    let mut pos = 0;
    std::iter::from_fn(move || {
        loop {
            match reader.next_event()? {
                Ok(MessageReadEvent::ReadRequest(n)) => {
                    let n = n.min(bytes.len() - pos);
                    reader.insert(n).copy_from_slice(&bytes[pos..pos + n]);
                    reader.notify_read(n);
                    pos += n;
                }
                Ok(MessageReadEvent::Message(m)) => return Some(Ok(m)),
                Err(e) => return Some(Err(e)),
            }
        }
    })
}

/// The largest record or (uncompressed) chunk a bag may hold: rosbag2 and
/// our writer make chunks of a few megabytes.
pub const RECORD_LIMIT: usize = 256 << 20;

/// The ROS distribution this build speaks (the bag's `ROS_DISTRO`).
pub const ROS_DISTRO: &str = if cfg!(feature = "humble") {
    "humble"
} else {
    "jazzy"
};

/// Reads the input topics of a bag, in receive-time order.
pub fn read_inputs(path: &Path, topics: &InputTopics) -> Result<BagInputs, BagError> {
    let file = mcap_file(path)?;
    let fmt = |problem: String| BagError::Format {
        path: file.clone(),
        problem,
    };
    let bytes = std::fs::read(&file).map_err(|e| BagError::Io {
        path: file.clone(),
        problem: e.to_string(),
    })?;
    let wanted = [
        (&topics.faces, FACES),
        (&topics.light, LIGHT),
        (&topics.touch, TOUCH),
        (&topics.agenda, AGENDA),
        (&topics.behaviour, BEHAVIOUR),
    ];
    let start_topic = start_state_topic(&topics.state);
    let stream = bounded_messages(&bytes);
    let mut out = BagInputs::default();
    let mut raw: Vec<(i64, &str, Vec<u8>)> = Vec::new();
    let mut ticks: Vec<(i64, bool)> = Vec::new();
    for (k, m) in stream.enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                if k == 0 {
                    return Err(fmt(format!("not an MCAP file: {e}")));
                }
                let why = format!("stopped after {k} messages: {e}");
                out.truncated = Some(why);
                break;
            }
        };
        if m.channel.topic == topics.state
            && m.channel.schema.as_ref().is_some_and(|s| s.name == STATE)
        {
            let fallback = cdr::decode::<msg::DecisionState>(&m.data).is_ok_and(|s| s.fallback);
            ticks.push((m.log_time.min(i64::MAX as u64) as i64, fallback));
            continue;
        }
        if m.channel.topic == start_topic
            && m.channel.schema.as_ref().is_some_and(|s| s.name == START)
        {
            if out.start_state.is_none() {
                out.start_state = Some(decode_start(&m.data).map_err(|e| {
                    fmt(format!("topic {start_topic}: unreadable start state: {e}"))
                })?);
            }
            continue;
        }
        let Some((_, ty)) = wanted.iter().find(|(t, _)| **t == m.channel.topic) else {
            continue;
        };
        let schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or("");
        if schema != *ty {
            return Err(fmt(format!(
                "topic {} has type {schema:?}, expected {ty}",
                m.channel.topic
            )));
        }
        if m.channel.message_encoding != "cdr" {
            return Err(fmt(format!(
                "topic {} is encoded as {:?}, expected cdr",
                m.channel.topic, m.channel.message_encoding
            )));
        }
        raw.push((
            m.log_time.min(i64::MAX as u64) as i64,
            *ty,
            m.data.into_owned(),
        ));
    }
    // Decompression is sequential; decoding is not (cores are free offline).
    use rayon::prelude::*;
    out.messages = raw
        .into_par_iter()
        .map(|(log_ns, ty, data)| BagInput {
            log_ns,
            input: decode_input(ty, &data),
        })
        .collect();
    if out.messages.is_empty() {
        return Err(fmt(format!(
            "none of the input topics ({}, {}, {}, {}) has a message",
            topics.faces, topics.light, topics.touch, topics.agenda
        )));
    }
    // Receive order is what the node saw; a stable sort keeps ties in file
    // order.
    out.messages.sort_by_key(|m| m.log_ns);
    ticks.sort_unstable();
    (out.tick_times, out.tick_fallbacks) = ticks.into_iter().unzip();
    Ok(out)
}
