//! The DDS side of the node: the participant and how far its discovery
//! reaches, the domain, QoS profiles, and typed topics.

use crate::ros::args::RosArgs;
use anyhow::{Context as _, Result};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, Node, Publisher, Subscription};
use serde::Serialize;

/// How far discovery reaches, from `ROS_AUTOMATIC_DISCOVERY_RANGE` (Iron and
/// later) or `ROS_LOCALHOST_ONLY=1` (Humble).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Every interface (ROS's default, `SUBNET`).
    Subnet,
    /// Only the loopback interface. `OFF` is treated so too: RustDDS cannot
    /// disable discovery, and loopback is the nearest it offers.
    Localhost,
}

impl DiscoveryRange {
    pub fn from_env() -> Result<DiscoveryRange> {
        Self::parse(
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
            std::env::var("ROS_LOCALHOST_ONLY").ok().as_deref(),
        )
    }

    /// The range the two variables give; the newer one wins when set.
    pub fn parse(range: Option<&str>, localhost_only: Option<&str>) -> Result<DiscoveryRange> {
        match range.unwrap_or("").trim().to_ascii_uppercase().as_str() {
            "LOCALHOST" | "OFF" => return Ok(DiscoveryRange::Localhost),
            "SUBNET" | "SYSTEM_DEFAULT" => return Ok(DiscoveryRange::Subnet),
            "" => {}
            other => anyhow::bail!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE={other} is not one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT"
            ),
        }
        Ok(match localhost_only.map(str::trim) {
            Some("1") => DiscoveryRange::Localhost,
            _ => DiscoveryRange::Subnet,
        })
    }
}

/// A DDS participant on `domain_id`, its discovery limited as `range` says.
pub fn context(domain_id: u16, range: DiscoveryRange) -> Result<Context> {
    use ros2_client::dds::rustdds::DomainParticipantBuilder;
    let mut b = DomainParticipantBuilder::new(domain_id);
    if range == DiscoveryRange::Localhost {
        b = b.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let dp = b
        .build()
        .map_err(|e| anyhow::anyhow!("DDS participant (domain {domain_id}): {e:?}"))?;
    Context::from_domain_participant(dp)
        .map_err(|e| anyhow::anyhow!("ROS context (domain {domain_id}): {e:?}"))
}

/// Reads `ROS_DOMAIN_ID` as ROS does (unset or empty: 0).
pub fn domain_id_from_env() -> Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => {
            let id: u16 = v
                .trim()
                .parse()
                .with_context(|| format!("ROS_DOMAIN_ID={v} is not a number"))?;
            anyhow::ensure!(id <= 232, "ROS_DOMAIN_ID={id} is out of range (0..232)");
            Ok(id)
        }
        _ => Ok(0),
    }
}

pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 5 })
}

pub fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// How soon a subscriber of the commands can tell the node is gone: the
/// participant asserts its liveliness by itself, and a killed process stops.
pub const COMMAND_LIVELINESS_LEASE: std::time::Duration = std::time::Duration::from_secs(2);

/// The commands: latched, and with a liveliness lease, so that a behaviour
/// layer sees a dead node (its liveliness-changed event) instead of
/// carrying out the last command for ever.
pub fn command_qos() -> QosProfile {
    latched_qos()
        .liveliness(ros2_client::qos::Liveliness::Automatic)
        .liveliness_lease(Some(COMMAND_LIVELINESS_LEASE))
}

pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default().history(History::KeepLast { depth })
}

/// A topic's remapped, parsed ROS name.
pub fn ros_name(ros: &RosArgs, namespace: &str, name: &str) -> Result<Name> {
    parse_name(&ros.remap(name, namespace))
}

/// A resolved topic name, parsed.
pub fn parse_name(full: &str) -> Result<Name> {
    Name::parse(full).map_err(|e| anyhow::anyhow!("topic {full}: {e:?}"))
}

/// Subscribes to `name` of type `pkg/msg/Type`.
pub fn subscribe<D: serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    name: &Name,
    ty: (&str, &str),
    qos: QosProfile,
) -> Result<Subscription<D>> {
    let topic = node
        .create_topic(name, MessageTypeName::new(ty.0, ty.1), &qos)
        .map_err(|e| anyhow::anyhow!("topic {name:?}: {e:?}"))?;
    node.create_subscription(&topic, Some(qos))
        .map_err(|e| anyhow::anyhow!("subscribing to {name:?}: {e:?}"))
}

/// Advertises `name` of type `pkg/msg/Type`.
pub fn advertise<D: Serialize>(
    node: &mut Node,
    name: &Name,
    ty: (&str, &str),
    qos: QosProfile,
) -> Result<Publisher<D>> {
    let topic = node
        .create_topic(name, MessageTypeName::new(ty.0, ty.1), &qos)
        .map_err(|e| anyhow::anyhow!("topic {name:?}: {e:?}"))?;
    node.create_publisher(&topic, Some(qos))
        .map_err(|e| anyhow::anyhow!("publishing {name:?}: {e:?}"))
}

/// The QoS of ROS's own discovery topic, as rmw writes it: reliable,
/// transient local.
pub fn discovery_qos() -> ros2_client::dds::rustdds::QosPolicies {
    use ros2_client::dds::rustdds::{QosPolicyBuilder, policy};
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: ros2_client::dds::rustdds::Duration::from_millis(100),
        })
        .durability(policy::Durability::TransientLocal)
        .history(policy::History::KeepLast { depth: 8 })
        .build()
}

/// A plain DDS reader of `topic` (no `rt/` prefix: ROS's own discovery
/// topics), with [`discovery_qos`].
pub fn dds_reader<D: serde::de::DeserializeOwned + 'static>(
    context: &Context,
    topic: &str,
    type_name: &str,
) -> Result<ros2_client::dds::rustdds::no_key::DataReader<D>> {
    use ros2_client::dds::rustdds::TopicKind;
    let qos = discovery_qos();
    let dp = context.domain_participant();
    let t = dp
        .create_topic(topic.into(), type_name.into(), &qos, TopicKind::NoKey)
        .map_err(|e| anyhow::anyhow!("topic {topic}: {e:?}"))?;
    dp.create_subscriber(&qos)
        .and_then(|s| s.create_datareader_no_key_cdr::<D>(&t, Some(qos.clone())))
        .map_err(|e| anyhow::anyhow!("reading {topic}: {e:?}"))
}

#[cfg(test)]
mod tests {
    use super::DiscoveryRange::{self, *};

    #[test]
    fn discovery_range_follows_the_ros_variables() {
        let p = |r, l| DiscoveryRange::parse(r, l).unwrap();
        assert_eq!(p(None, None), Subnet);
        assert_eq!(p(None, Some("1")), Localhost);
        assert_eq!(p(None, Some("0")), Subnet);
        assert_eq!(p(Some("localhost"), None), Localhost);
        assert_eq!(p(Some("OFF"), None), Localhost);
        assert_eq!(
            p(Some("SUBNET"), Some("1")),
            Subnet,
            "the newer variable wins"
        );
        assert_eq!(p(Some(""), Some("1")), Localhost);
        assert!(DiscoveryRange::parse(Some("galaxy"), None).is_err());
    }
}
