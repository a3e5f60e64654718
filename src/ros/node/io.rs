//! The node's topics: the four input subscriptions, `/clock`, the peers'
//! discovery entries, and the three outputs (the latched command, the state,
//! `/diagnostics`).

use super::RunSummary;
use crate::decision::{Input, TickOutput};
use crate::msg::{self, Topics};
use crate::ros::dds::{self, advertise, command_qos, reliable_qos, sensor_qos, subscribe};
use crate::ros::distro::{self, DistroWatch};
use anyhow::Result;
use futures::stream::{LocalBoxStream, StreamExt};
use ros2_client::{MessageInfo, Publisher, ReadResult};

type Sub<T> = ros2_client::Subscription<T>;
pub(super) type InputSubscriptions = (
    Sub<msg::Detection2DArray>,
    Sub<msg::Illuminance>,
    Sub<msg::Touch>,
    Sub<msg::AgendaEvent>,
);

/// The four input subscriptions (`t`: resolved and remapped names).
pub(super) fn subscribe_inputs(
    node: &mut ros2_client::Node,
    t: &Topics,
) -> Result<InputSubscriptions> {
    let name = dds::parse_name;
    Ok((
        subscribe(node, &name(&t.faces)?, msg::FACES_TYPE, sensor_qos())?,
        subscribe(node, &name(&t.light)?, msg::LIGHT_TYPE, sensor_qos())?,
        // A press is an event, not a reading: touch and agenda events must
        // not be lost (reliable, with a queue).
        subscribe(node, &name(&t.touch)?, msg::TOUCH_TYPE, reliable_qos(32))?,
        subscribe(node, &name(&t.agenda)?, msg::AGENDA_TYPE, reliable_qos(32))?,
    ))
}

/// The four inputs as one stream, each message as it arrives (the streams
/// take turns, so a flood on one does not starve the others).
pub(super) fn input_stream(
    (faces, light, touch, agenda): &InputSubscriptions,
) -> LocalBoxStream<'_, ReadResult<(Input, MessageInfo)>> {
    fn of<'a, M: 'static>(
        stream: impl futures::Stream<Item = ReadResult<(M, MessageInfo)>> + 'a,
        input: fn(M) -> Input,
    ) -> LocalBoxStream<'a, ReadResult<(Input, MessageInfo)>> {
        stream
            .map(move |m| m.map(|(m, i)| (input(m), i)))
            .boxed_local()
    }
    futures::stream::select_all([
        of(faces.async_stream(), Input::Faces),
        of(light.async_stream(), Input::Light),
        of(touch.async_stream(), Input::Touch),
        of(agenda.async_stream(), Input::Agenda),
    ])
    .boxed_local()
}

/// `/clock`, for simulated time (rclcpp's clock QoS: best effort, the
/// latest sample).
pub(super) fn subscribe_clock(
    node: &mut ros2_client::Node,
    name: &ros2_client::Name,
) -> Result<Sub<msg::Clock>> {
    let qos = sensor_qos().history(ros2_client::qos::History::KeepLast { depth: 1 });
    subscribe(node, name, msg::CLOCK_TYPE, qos)
}

/// A warning for each peer participant that speaks the other ROS 2
/// distribution's discovery format (`distro`), read from every peer's
/// `ros_discovery_info` in both layouts.
pub(super) fn distro_warnings(
    context: &ros2_client::Context,
) -> Result<LocalBoxStream<'static, String>> {
    use futures::future::ready;
    let ours = dds::dds_reader::<distro::layouts::Ours>(context, distro::TOPIC, distro::TYPE)?;
    let other = dds::dds_reader::<distro::layouts::Other>(context, distro::TOPIC, distro::TYPE)?;
    let both = futures::stream::select(
        ours.async_sample_stream()
            .map(|e| e.map(futures::future::Either::Left)),
        other
            .async_sample_stream()
            .map(|e| e.map(futures::future::Either::Right)),
    );
    let mut watch = DistroWatch::default();
    Ok(both
        .filter_map(move |e| {
            use futures::future::Either::{Left, Right};
            ready(match e {
                Ok(Left(e)) => watch.ours(prefix(e.sample_info().writer_guid()), e.value()),
                Ok(Right(e)) => watch.other(prefix(e.sample_info().writer_guid()), e.value()),
                Err(_) => None,
            })
        })
        .boxed_local())
}

/// A participant's GUID prefix.
fn prefix(writer: ros2_client::dds::rustdds::GUID) -> [u8; 12] {
    let mut p = [0; 12];
    p.copy_from_slice(&writer.to_bytes()[..12]);
    p
}

pub(super) struct Outputs {
    pub(super) action: Publisher<msg::ActionCommand>,
    pub(super) state: Publisher<msg::DecisionState>,
    pub(super) diagnostics: Publisher<msg::DiagnosticArray>,
    /// What the behaviour layer reported, as the loop credited it (with a
    /// behaviour action only).
    pub(super) behaviour: Option<Publisher<msg::BehaviourReport>>,
}

impl Outputs {
    /// `t`: resolved and remapped names.
    pub(super) fn advertise(
        node: &mut ros2_client::Node,
        t: &Topics,
        diagnostics: &ros2_client::Name,
        feedback: bool,
    ) -> Result<Outputs> {
        let name = dds::parse_name;
        Ok(Outputs {
            // Latched: a behaviour layer that joins late gets the command.
            action: advertise(node, &name(&t.action)?, msg::ACTION_TYPE, command_qos())?,
            state: advertise(node, &name(&t.state)?, msg::STATE_TYPE, reliable_qos(10))?,
            diagnostics: advertise(node, diagnostics, msg::DIAGNOSTICS_TYPE, reliable_qos(10))?,
            behaviour: match feedback {
                true => Some(advertise(
                    node,
                    &name(&t.behaviour)?,
                    msg::BEHAVIOUR_TYPE,
                    reliable_qos(10),
                )?),
                false => None,
            },
        })
    }
}

/// The tick's command (when it changed) and state.
pub(super) fn publish(out: &Outputs, tick: &TickOutput, summary: &mut RunSummary) {
    if let Some(cmd) = &tick.command {
        summary.commands += 1;
        if let Err(e) = out.action.publish(cmd.clone()) {
            tracing::warn!("action command not published: {e:?}");
        }
    }
    if let Err(e) = out.state.publish(tick.state.clone()) {
        tracing::warn!("decision state not published: {e:?}");
    }
}
