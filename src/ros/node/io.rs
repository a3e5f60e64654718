//! The node's topics: the four input subscriptions and the three outputs
//! (the latched command, the state, `/diagnostics`).

use super::RunSummary;
use crate::decision::{Input, TickOutput};
use crate::msg::{self, Topics};
use crate::ros::dds::{self, advertise, command_qos, reliable_qos, sensor_qos, subscribe};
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

pub(super) struct Outputs {
    pub(super) action: Publisher<msg::ActionCommand>,
    pub(super) state: Publisher<msg::DecisionState>,
    pub(super) diagnostics: Publisher<msg::DiagnosticArray>,
}

impl Outputs {
    /// `t`: resolved and remapped names.
    pub(super) fn advertise(
        node: &mut ros2_client::Node,
        t: &Topics,
        diagnostics: &ros2_client::Name,
    ) -> Result<Outputs> {
        let name = dds::parse_name;
        Ok(Outputs {
            // Latched: a behaviour layer that joins late gets the command.
            action: advertise(node, &name(&t.action)?, msg::ACTION_TYPE, command_qos())?,
            state: advertise(node, &name(&t.state)?, msg::STATE_TYPE, reliable_qos(10))?,
            diagnostics: advertise(node, diagnostics, msg::DIAGNOSTICS_TYPE, reliable_qos(10))?,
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
