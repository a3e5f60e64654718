# Mini's artificial biology: the numbers of the motivational model.
#
# Shared by the simulator, the trainer, the ROS 2 node and bag replay. Every
# policy file records the SHA-256 of this configuration in canonical form
# (`mini-decision config-hash` prints it), so changing a number here makes
# older policies visibly "trained against another model".
#
# The set and order of processes and actions is fixed by the observation and
# policy contracts (docs/spec.md section 3); this file gives their numbers. Unknown
# keys, missing keys and out-of-range values are rejected with the key's path.

# One model step is this much robot time (the node ticks at the same period).
step_seconds: 0.5

# Table 2. variation: drift per step; ideal: the value without deficit;
# stimulus: what boosts the related motivation (Eq. 4); alpha: its gain.
processes:
  sleep:                 { variation: 0.2,  ideal: 0,   stimulus: not_light, alpha: 2.5e-3 }
  social_entertainment:  { variation: -0.3, ideal: 100, stimulus: user,      alpha: 2.5e-3 }
  self_entertainment:    { variation: -0.3, ideal: 100, stimulus: not_user,  alpha: 2.5e-3 }
  cognitive_interaction: { variation: -0.2, ideal: 100, stimulus: user,      alpha: 2.5e-3 }
  physical_interaction:  { variation: -0.2, ideal: 100, stimulus: user,      alpha: 2.5e-3 }
  stress:                { variation: 0.1,  ideal: 0,   stimulus: none,      alpha: 0 }
  energy:                { variation: -0.2, ideal: 100, stimulus: none,      alpha: 0 }

# Table 4. effects: change per step on top of the drift, applied only when
# `needs` holds (none | user | dark). success_chance: the chance that the
# effect happens in simulation (on the robot the world decides: a touch
# during `request_affect`, a user who comes after `call_user`).
# clears: the agenda kind the action serves (activity | reminder).
actions:
  sleep:            { effects: { sleep: -2.0, energy: 0.4 }, needs: dark }
  wait:             { effects: { energy: 2.3 } }
  play_with_user:   { effects: { energy: -0.4, social_entertainment: 2.8 }, needs: user }
  play_alone:       { effects: { energy: -0.2, self_entertainment: 2.5 } }
  talk:             { effects: { energy: -0.2, cognitive_interaction: 2.6 }, needs: user }
  meditate:         { effects: { energy: 0.1, stress: -2.2 } }
  request_affect:   { effects: { physical_interaction: 3.2 }, needs: user, success_chance: 0.7 }
  call_user:        { success_chance: 0.5 }
  planned_activity: { clears: activity }
  tell_reminder:    { clears: reminder }

# Table 3.
stimuli:
  # Light intensity below this is dark (Table 3; the article's text has it reversed).
  dark_below: 5.0
  # User intensity rises this much per second while a face is seen and falls
  # as much when not, within [0, 100]; the user is present iff it is above 0.
  user_rate_per_second: 1.0

# Eq. 5-7 and Table 6.
reward:
  # What the step reward pays for. `article`: Eq. 5 (change of PhysWb, the
  # social reward, +dominant_bonus for any reduction of the dominant
  # deficit). `{drive: {exponent: E, scale: K}}`: drive reduction D(s) - D(s')
  # with D = K * sum_i (d_i / 100)^E, plus the social reward and the death
  # penalty, no bonus; `depleting_exponent: F` inside it uses F instead of E
  # for the processes whose ideal is 100 (docs/decisions/0022-wellbeing-reward.md).
  kind: article
  # Eq. 7 weights each deficit by w_i = cv_i / 100 (`current_value`, the
  # article's literal formula); `uniform` uses w_i = 1. See docs/model.md.
  wellbeing_weighting: current_value
  # Added when the action reduced the deficit of the dominant motivation.
  dominant_bonus: 1.0
  # Replaces the bonus when a deficit reaches `death_deficit`; ends the episode.
  death_penalty: -10.0
  death_deficit: 100.0
  # Serving a pending agenda event while the user is present (Table 6).
  social: { low: 2.0, moderate: 3.0, high: 4.0 }
