//! Tells when peers speak another ROS 2 distribution's discovery format.
//! Every ROS 2 participant publishes its nodes on `ros_discovery_info`;
//! Humble's node identifiers (Gid) have 24 bytes, Iron's and later 16. A
//! peer of the other format cannot read this node's entry, so the node is
//! missing from its `ros2 node list` and `ros2 param` while topics still
//! flow: the node says so in its log instead of vanishing silently.
//!
//! Each entry is read in both layouts: a peer of this build's distribution
//! shows its nodes in this build's layout; one whose nodes show only in the
//! other layout speaks the other distribution. The names are read as the
//! bytes they are on the wire ([`WireString`]): a layout that does not fit
//! gives names that are not names, never a decoding warning per sample
//! (decision 0035).

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The DDS topic and type every ROS 2 participant publishes its nodes on.
pub const TOPIC: &str = "ros_discovery_info";
pub const TYPE: &str = "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_";

/// Humble's `rmw_dds_common/msg/Gid`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gid24 {
    pub data: [u8; 24],
}

/// Iron's and later `rmw_dds_common/msg/Gid`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gid16 {
    pub data: [u8; 16],
}

/// A CDR string as its bytes, the closing NUL included. On the wire a
/// string is a `sequence<uint8>` of the same length, so a misread layout
/// decodes into bytes that fail [`WireString::text`] instead of into the
/// decoder's warning that a string lacks its NUL.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct WireString(pub Vec<u8>);

impl WireString {
    /// The text, when the bytes are a string: UTF-8 closed by one NUL.
    pub fn text(&self) -> Option<&str> {
        let (last, text) = self.0.split_last()?;
        (*last == 0).then(|| std::str::from_utf8(text).ok())?
    }
}

impl From<&str> for WireString {
    fn from(s: &str) -> Self {
        let mut b = s.as_bytes().to_vec();
        b.push(0);
        WireString(b)
    }
}

/// `rmw_dds_common/msg/NodeEntitiesInfo`, over either Gid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeEntities<G> {
    pub node_namespace: WireString,
    pub node_name: WireString,
    pub reader_gid_seq: Vec<G>,
    pub writer_gid_seq: Vec<G>,
}

/// `rmw_dds_common/msg/ParticipantEntitiesInfo`, over either Gid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticipantEntities<G> {
    pub gid: G,
    pub node_entities_info_seq: Vec<NodeEntities<G>>,
}

/// This build's distribution and the other one, with their layouts.
#[cfg(feature = "humble")]
pub mod layouts {
    pub const OURS: &str = "humble";
    pub const OTHER: &str = "jazzy";
    pub const OTHER_FEATURES: &str = "the default features (Iron, Jazzy and later)";
    pub type Ours = super::ParticipantEntities<super::Gid24>;
    pub type Other = super::ParticipantEntities<super::Gid16>;
}

/// This build's distribution and the other one, with their layouts.
#[cfg(not(feature = "humble"))]
pub mod layouts {
    pub const OURS: &str = "jazzy";
    pub const OTHER: &str = "humble";
    pub const OTHER_FEATURES: &str = "`--no-default-features --features humble`";
    pub type Ours = super::ParticipantEntities<super::Gid16>;
    pub type Other = super::ParticipantEntities<super::Gid24>;
}

/// The distributions whose discovery format this build speaks: Humble's
/// 24-byte Gid, or the 16-byte one of Iron and every later distribution.
pub const SPOKEN: &[&str] = if cfg!(feature = "humble") {
    &["humble"]
} else {
    &["iron", "jazzy", "kilted", "lyrical", "rolling"]
};

/// What to say of `ROS_DISTRO` at start: a warning when it names a
/// distribution this build cannot speak to. Unset says nothing: rclpy from
/// wheels, a bare container or a systemd unit set none, and the peers'
/// discovery entries (`DistroWatch`) tell a mismatch better than a variable.
pub fn env_mismatch(ros_distro: Option<&str>) -> Option<String> {
    let d = ros_distro?.trim();
    if d.is_empty() || SPOKEN.contains(&d) {
        return None;
    }
    Some(if d == layouts::OTHER {
        format!(
            "ROS_DISTRO={d}, and this node is built for {}: peers of {d} will not see it in              `ros2 node list` or reach its parameters. Rebuild it with {}.",
            SPOKEN.join(", "),
            layouts::OTHER_FEATURES
        )
    } else {
        format!(
            "ROS_DISTRO={d} is not a distribution this build knows; it speaks to {}",
            SPOKEN.join(", ")
        )
    })
}

/// The nodes of an entry whose names are ROS names (a misread layout gives
/// none, or garbage).
pub fn node_names<G>(e: &ParticipantEntities<G>) -> Vec<String> {
    let name_ok = |n: &str| {
        let mut c = n.chars();
        c.next()
            .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
            && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    let ns_ok = |ns: &str| ns == "/" || (ns.starts_with('/') && ns[1..].split('/').all(name_ok));
    e.node_entities_info_seq
        .iter()
        .filter_map(|n| Some((n.node_namespace.text()?, n.node_name.text()?)))
        .filter(|(ns, name)| name_ok(name) && ns_ok(ns))
        .map(|(ns, name)| format!("{}/{name}", ns.trim_end_matches('/')))
        .collect()
}

/// What has been read of each peer participant (by its GUID prefix).
#[derive(Default)]
pub struct DistroWatch {
    peers: HashMap<[u8; 12], Peer>,
}

#[derive(Default)]
struct Peer {
    ours: usize,
    other: Vec<String>,
    told: bool,
}

impl DistroWatch {
    /// An entry of `participant` read in this build's layout.
    pub fn ours(&mut self, participant: [u8; 12], e: &layouts::Ours) -> Option<String> {
        let p = self.peers.entry(participant).or_default();
        p.ours = p.ours.max(node_names(e).len());
        Self::verdict(p)
    }

    /// An entry of `participant` read in the other distribution's layout.
    pub fn other(&mut self, participant: [u8; 12], e: &layouts::Other) -> Option<String> {
        let p = self.peers.entry(participant).or_default();
        let names = node_names(e);
        if names.len() > p.other.len() {
            p.other = names;
        }
        Self::verdict(p)
    }

    /// Participants found speaking the other distribution.
    pub fn mismatched(&self) -> usize {
        self.peers.values().filter(|p| p.told).count()
    }

    /// The warning, once per participant whose nodes show only in the
    /// other layout.
    fn verdict(p: &mut Peer) -> Option<String> {
        if p.told || p.other.len() <= p.ours {
            return None;
        }
        p.told = true;
        Some(format!(
            "peer nodes {} speak ROS 2 {}'s discovery format, and this node is built for {}: \
             they cannot see it in `ros2 node list` or reach its parameters (topics still \
             flow). Rebuild it with {} to match them.",
            p.other.join(", "),
            layouts::OTHER,
            layouts::OURS,
            layouts::OTHER_FEATURES
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::cdr;

    fn entry<G: Clone>(gid: G, names: &[&str]) -> ParticipantEntities<G> {
        ParticipantEntities {
            gid: gid.clone(),
            node_entities_info_seq: names
                .iter()
                .map(|n| NodeEntities {
                    node_namespace: "/".into(),
                    node_name: WireString::from(*n),
                    reader_gid_seq: vec![gid.clone(); 3],
                    writer_gid_seq: vec![gid.clone(); 5],
                })
                .collect(),
        }
    }

    /// A peer's entry, as its bytes arrive, read in both layouts.
    fn read_both(watch: &mut DistroWatch, who: [u8; 12], bytes: &[u8]) -> Option<String> {
        let a = cdr::decode::<layouts::Ours>(bytes)
            .ok()
            .and_then(|e| watch.ours(who, &e));
        let b = cdr::decode::<layouts::Other>(bytes)
            .ok()
            .and_then(|e| watch.other(who, &e));
        a.or(b)
    }

    #[test]
    fn ros_distro_is_told_only_when_it_names_another_format() {
        assert_eq!(env_mismatch(None), None);
        assert_eq!(env_mismatch(Some("")), None);
        for d in SPOKEN {
            assert_eq!(env_mismatch(Some(d)), None, "{d}");
        }
        let other = env_mismatch(Some(layouts::OTHER)).expect("the other format is told");
        assert!(other.contains(layouts::OTHER_FEATURES), "{other}");
        let odd = env_mismatch(Some("ardent")).expect("an unknown name is told");
        assert!(odd.contains("ardent"), "{odd}");
    }

    #[test]
    fn a_peer_of_the_other_distribution_is_told_once_and_ours_never() {
        let gid16 = Gid16 { data: [7; 16] };
        let mut gid24 = Gid24 { data: [0; 24] };
        gid24.data[..16].copy_from_slice(&[7; 16]); // Humble pads with zeros
        let humble = cdr::encode(&entry(gid24, &["camera_driver", "behaviour"]));
        let jazzy = cdr::encode(&entry(gid16, &["camera_driver", "behaviour"]));
        let (same, other) = if layouts::OURS == "humble" {
            (humble, jazzy)
        } else {
            (jazzy, humble)
        };
        let mut watch = DistroWatch::default();
        assert_eq!(read_both(&mut watch, [1; 12], &same), None);
        let told = read_both(&mut watch, [2; 12], &other).expect("the other format is told");
        assert!(told.contains("/camera_driver, /behaviour"), "{told}");
        assert!(told.contains(layouts::OTHER_FEATURES), "{told}");
        assert_eq!(read_both(&mut watch, [2; 12], &other), None, "once");
        assert_eq!(watch.mismatched(), 1);
        // A participant without nodes says nothing either way.
        let empty = cdr::encode(&entry(Gid16 { data: [0; 16] }, &[]));
        assert_eq!(read_both(&mut watch, [3; 12], &empty), None);
    }

    /// Names on the wire are strings: a name read as bytes is the text the
    /// string encoding holds, and bytes that are no string give no text.
    #[test]
    fn a_wire_string_is_a_cdr_string() {
        #[derive(Serialize)]
        struct Named {
            name: String,
        }
        let as_string = cdr::encode(&Named {
            name: "face_detector".into(),
        });
        let as_bytes = cdr::encode(&WireString::from("face_detector"));
        assert_eq!(as_string, as_bytes);
        let back: WireString = cdr::decode(&as_string).unwrap();
        assert_eq!(back.text(), Some("face_detector"));
        assert_eq!(WireString(b"abc".to_vec()).text(), None, "no NUL");
        assert_eq!(WireString(vec![0xff, 0]).text(), None, "not UTF-8");
        assert_eq!(WireString(Vec::new()).text(), None);
    }
}
