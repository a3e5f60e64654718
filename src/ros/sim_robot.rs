//! A simulated Mini on real DDS: after each decision it hears (the node's
//! `DecisionState`), it draws what the simulated world does during that
//! action and publishes it as the robot's drivers would — face detections,
//! illuminance, touch presses, agenda events — so the whole pipeline runs
//! without a robot.

use super::args::RosArgs;
use super::dds::{self, DiscoveryRange, advertise, reliable_qos, sensor_qos, subscribe};
use super::params::NodeConfig;
use crate::clock::wall_ns;
use crate::decision::action_of_code;
use crate::model::{Action, AgendaKind, Model, State};
use crate::msg::{self, AGENDA_TYPE, FACES_TYPE, LIGHT_TYPE, STATE_TYPE, TOUCH_TYPE};
use crate::world::{SimConfig, SimWorld, World};
use anyhow::Result;
use futures::StreamExt;
use ros2_client::{Name, NodeName, NodeOptions};
use std::time::Duration;

/// The model state a `DecisionState` describes.
fn state_of(s: &msg::DecisionState) -> State {
    State {
        values: s.processes,
        light: s.light,
        user: s.user,
        agenda: crate::decision::inputs::agenda_event(s.agenda_kind, s.agenda_priority),
    }
}

/// A face detection as a face detector would report it.
fn face(stamp_ns: i64, n: u64) -> msg::Detection2D {
    msg::Detection2D {
        header: msg::Header::at(stamp_ns, "camera"),
        bbox: msg::BoundingBox2D {
            center: msg::Pose2D {
                position: msg::Point2D {
                    x: 320.0 + (n % 7) as f64,
                    y: 220.0,
                },
                theta: 0.0,
            },
            size_x: 120.0,
            size_y: 150.0,
        },
        id: "user".into(),
        ..msg::Detection2D::face(0.9 + 0.05 * ((n % 3) as f64 - 1.0))
    }
}

/// Runs until `shutdown`; `seed` fixes the simulated world's draws.
pub async fn run(
    domain_id: u16,
    ros: &RosArgs,
    cfg: &NodeConfig,
    sim: SimConfig,
    model: Model,
    seed: u64,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<()> {
    let context = dds::context(domain_id, DiscoveryRange::from_env()?)?;
    let namespace = ros.namespace.clone().unwrap_or_else(|| "/".into());
    let mut node = context
        .new_node(
            NodeName::new(&namespace, "mini_sim_robot")
                .map_err(|e| anyhow::anyhow!("node name: {e:?}"))?,
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .map_err(|e| anyhow::anyhow!("simulated robot node: {e:?}"))?;
    let name = |n: &str| {
        Name::parse(&ros.remap(n, &namespace)).map_err(|e| anyhow::anyhow!("topic {n}: {e:?}"))
    };
    let t = &cfg.topics;
    let faces =
        advertise::<msg::Detection2DArray>(&mut node, &name(&t.faces)?, FACES_TYPE, sensor_qos())?;
    let light =
        advertise::<msg::Illuminance>(&mut node, &name(&t.light)?, LIGHT_TYPE, sensor_qos())?;
    let touch = advertise::<msg::Touch>(&mut node, &name(&t.touch)?, TOUCH_TYPE, reliable_qos(32))?;
    let agenda =
        advertise::<msg::AgendaEvent>(&mut node, &name(&t.agenda)?, AGENDA_TYPE, reliable_qos(32))?;
    let states =
        subscribe::<msg::DecisionState>(&mut node, &name(&t.state)?, STATE_TYPE, reliable_qos(10))?;
    let spinner = node
        .spinner()
        .map_err(|e| anyhow::anyhow!("spinner: {e:?}"))?;
    let spin = tokio::spawn(spinner.spin());

    let mut world = SimWorld::new(sim, seed);
    world.reset(&model, crate::world::sim::Init::Ideal, Some(seed));
    let mut events = 0u64;
    let mut n = 0u64;
    let mut stream = std::pin::pin!(states.async_stream());
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        let s = tokio::select! {
            _ = &mut shutdown => break,
            Some(r) = stream.next() => match r {
                Ok((s, _)) => s,
                Err(e) => {
                    tracing::warn!("simulated robot: undecodable state: {e:?}");
                    continue;
                }
            },
        };
        n += 1;
        let action = action_of_code(s.action).unwrap_or(Action::Wait);
        let seen = world.perceive(&model, &state_of(&s), action);
        let now = wall_ns();
        let detections = if seen.face_seen {
            vec![face(now, n)]
        } else {
            Vec::new()
        };
        let sent = faces
            .publish(msg::Detection2DArray {
                header: msg::Header::at(now, "camera"),
                detections,
            })
            .is_ok()
            && light
                .publish(msg::Illuminance {
                    header: msg::Header::at(now, "light_sensor"),
                    illuminance: seen.light / 100.0 * cfg.lux_full_scale,
                    variance: 0.0,
                })
                .is_ok();
        if !sent {
            tracing::warn!("simulated robot: a sensor message was not sent");
        }
        if action == Action::RequestAffect && seen.action_succeeded {
            for pressed in [true, false] {
                let _ = touch.publish(msg::Touch {
                    header: msg::Header::at(now, "belly"),
                    sensor: msg::Touch::SENSOR_BELLY,
                    pressed,
                });
            }
        }
        if let Some(ev) = seen.agenda_arrival {
            events += 1;
            let (kind, what) = match ev.kind {
                AgendaKind::Activity => (msg::AgendaEvent::KIND_ACTIVITY, "activity"),
                AgendaKind::Reminder => (msg::AgendaEvent::KIND_REMINDER, "reminder"),
            };
            let _ = agenda.publish(msg::AgendaEvent {
                header: msg::Header::at(now, "agenda"),
                kind,
                priority: ev.priority as u8,
                id: format!("sim-{events}"),
                text: format!("simulated {what} #{events}"),
            });
        }
    }
    // Let the spinner finish (it holds the parameter services) before the
    // DDS participant goes, so that peers are told we left.
    drop(node); // tells the spinner to stop
    let _ = tokio::time::timeout(Duration::from_secs(1), spin).await;
    Ok(())
}
