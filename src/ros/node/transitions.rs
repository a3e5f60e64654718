//! The lifecycle in the running node: the requests of `ros2 lifecycle`,
//! each transition's callback (configure loads the policies; deactivate
//! and shutdown send the safe command first) and its transition events.

use super::policies::load_policies;
use super::running::Running;
use crate::msg;
use crate::policy::Policy;
use crate::ros::lifecycle::{self, Lifecycle};
use crate::ros::services::{LifecycleRequest, LifecycleServices, Replies};
use crate::ros::ticker::Ticker;
use futures::future::LocalBoxFuture;
use ros2_client::log::LogLevel;

impl Running<'_> {
    /// Answers a request to the lifecycle services: the transition happens
    /// now; the reply, which may wait for the client's reader to match
    /// (`Replies::send`), is the returned future, so that no tick waits
    /// for it.
    pub(super) fn answer_lifecycle<'s>(
        &mut self,
        sv: &'s LifecycleServices,
        replies: &'s Replies,
        req: LifecycleRequest,
    ) -> LocalBoxFuture<'s, ()> {
        use lifecycle::*;
        match req {
            LifecycleRequest::ChangeState(id, transition) => {
                let open = self
                    .policy
                    .shared
                    .lock()
                    .expect("config lock")
                    .remote_control;
                let asked = if open {
                    self.change_state(&transition)
                } else {
                    Err(format!(
                        "change_state refused: {}",
                        crate::ros::param_services::CLOSED
                    ))
                };
                let success = match asked {
                    Ok(()) => true,
                    Err(why) => {
                        (self.ros.say)(LogLevel::Warn, &why);
                        false
                    }
                };
                let answer = ChangeStateResponse { success };
                Box::pin(replies.send(&sv.change_state, "change_state", id, answer))
            }
            LifecycleRequest::GetState(id) => {
                let answer = GetStateResponse {
                    current_state: self.life.msg(),
                };
                Box::pin(replies.send(&sv.get_state, "get_state", id, answer))
            }
            LifecycleRequest::AvailableStates(id) => {
                let answer = GetAvailableStatesResponse {
                    available_states: all_states(),
                };
                let server = &sv.get_available_states;
                Box::pin(replies.send(server, "get_available_states", id, answer))
            }
            LifecycleRequest::AvailableTransitions(id) => {
                let answer = GetAvailableTransitionsResponse {
                    available_transitions: available(self.life),
                };
                let server = &sv.get_available_transitions;
                Box::pin(replies.send(server, "get_available_transitions", id, answer))
            }
            LifecycleRequest::TransitionGraph(id) => {
                let answer = GetAvailableTransitionsResponse {
                    available_transitions: graph(),
                };
                let server = &sv.get_transition_graph;
                Box::pin(replies.send(server, "get_transition_graph", id, answer))
            }
        }
    }

    /// A lifecycle transition asked for by `ros2 lifecycle set` (or by
    /// autostart): its callback, then the two transition events.
    pub(super) fn change_state(&mut self, asked: &lifecycle::Transition) -> Result<(), String> {
        let step = lifecycle::step(self.life, asked)?;
        let now = self.now().max(0) as u64;
        let [into, out] = lifecycle::events(&step, now);
        self.life = step.via;
        let _ = self.ros.transition_events.publish(into);
        match step.via {
            Lifecycle::Configuring => self.on_configure(),
            Lifecycle::Activating => {
                // The schedule starts now, and the first tick commands.
                self.schedule.ticker = Ticker::new(self.schedule.ticker.period());
                if let Some(sim) = self.schedule.sim_time.as_mut() {
                    sim.restart();
                }
                self.lp.command_again();
                self.ros.safe_sent = None;
            }
            Lifecycle::Deactivating => self.stand_down(),
            Lifecycle::ShuttingDown if step.from == Lifecycle::Active => self.stand_down(),
            _ => self.persist.saver.save(&self.lp, &self.persist.model_hash),
        }
        self.life = step.to;
        let _ = self.ros.transition_events.publish(out);
        (self.ros.say)(
            LogLevel::Info,
            &format!("lifecycle: {} -> {}", step.from.label(), step.to.label()),
        );
        Ok(())
    }

    /// configure: loads and validates the policies `policy_path` and
    /// `shadow_policy_path` name (the ones loaded at start, the first
    /// time). A refused file leaves the embedded policy (or no shadow).
    fn on_configure(&mut self) {
        if std::mem::take(&mut self.policy.loaded_at_start) {
            return;
        }
        // A copy: the parameters keep naming the files asked for.
        let mut cfg = self.policy.shared.lock().expect("config lock").clone();
        let (refused, shadow) = match load_policies(&mut cfg, "configure") {
            Ok(l) => {
                drop(self.lp.set_policy(Box::new(l.policy)));
                let refused = [l.policy_refused, l.shadow_refused];
                (refused.into_iter().flatten().collect(), l.shadow)
            }
            Err(e) => (vec![format!("the embedded policy: {e:#}")], None),
        };
        self.lp
            .set_shadow(shadow.map(|s| Box::new(s) as Box<dyn Policy>));
        self.policy.probation = None;
        self.policy.alarm = refused.first().cloned();
        for p in &refused {
            (self.ros.say)(LogLevel::Error, p);
        }
    }

    /// Stops commanding: the safe command (no action) goes out first, then
    /// the state is saved.
    pub(super) fn stand_down(&mut self) {
        let now = self.now();
        let none = msg::ActionCommand::none(
            msg::Header::at(now, ""),
            self.lp.tick_count(),
            self.lp.policy_id(),
        );
        if let Some(rec) = self.persist.recorder.as_mut()
            && let Err(e) = rec.write(&self.ros.topics.action, now, now, &none)
        {
            tracing::error!("recording: {e}");
        }
        let again = none.clone();
        if let Err(e) = self.ros.out.action.publish(none) {
            tracing::warn!("safe command not published: {e:?}");
        }
        self.ros.safe_sent = Some(again);
        // The behaviour under way is stopped with the commands.
        if let (Some(b), Some(none)) = (self.ros.behaviour.as_mut(), &self.ros.safe_sent) {
            b.command(none);
        }
        self.persist.saver.save(&self.lp, &self.persist.model_hash);
    }
}
