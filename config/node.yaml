# The node's ROS 2 parameters, as a standard ROS 2 parameters file:
#   mini-decision node --ros-args --params-file config/node.yaml
# Every value below is the built-in default; `ros2 param list /mini_decision`
# shows the same names, and `ros2 param set` changes them live where noted.
mini_decision:
  ros__parameters:
    # Active policy (live): relative to models_dir, or absolute inside it.
    # Empty: the policy embedded in the binary (models/rainbow-committed.onnx).
    policy_path: ""
    # Candidate policy evaluated beside the active one, never acting (live).
    shadow_policy_path: ""
    # Policy files are accepted only from under this directory.
    models_dir: models
    # Model tables (config/model.yaml format); empty: the embedded default.
    model_config: ""
    # Decision period (live).
    tick_period_s: 0.5
    # Tick on /clock (rosgraph_msgs/Clock, ROS time) instead of the wall
    # clock, as rclcpp nodes do; read at start.
    use_sim_time: false
    # Configure and activate at start, for systems without a lifecycle
    # manager; false: wait unconfigured for `ros2 lifecycle set` (read at start).
    autostart: true
    # false: other programs cannot change this node (set_parameters and
    # change_state are refused, with the reason); read at start.
    remote_control: true
    # Slower inference falls back to the heuristic for that tick (live).
    inference_deadline_ms: 5.0
    # A face counts when a detection's best score reaches this (live).
    face_score_threshold: 0.5
    # A face stream silent this long counts as no face (live).
    face_timeout_s: 1.0
    # A light stream silent this long is reported stale; its value is kept (live).
    light_timeout_s: 5.0
    # Lux that map to light intensity 100 (live).
    lux_full_scale: 500.0
    # Messages stamped further ahead of the clock are dropped (live).
    max_future_stamp_s: 1.0
    # Agenda events waiting beyond this many are refused (live; 1..10000).
    agenda_queue_max: 32
    # Saved state; empty: $ROS_HOME/mini_decision/state.json (~/.ros/...).
    state_file: ""
    # Save the state every this many ticks, and on shutdown (live; at most ten
    # saves a second: save_every_ticks x tick_period_s >= 0.1 s).
    save_every_ticks: 20
    # Period of /diagnostics (live).
    diagnostics_period_s: 1.0
    # A policy swapped in live is on probation this long (live; 0: none):
    # if more than policy_max_fallback_rate of its ticks fall back to the
    # heuristic (over at least 20 ticks), the previous policy is put back.
    policy_probation_s: 120.0
    policy_max_fallback_rate: 0.2
    # The behaviour layer's mini_decision_msgs/action/Behave server (relative
    # names move with the namespace): each command is sent to it as a goal,
    # and the model credits what it reports ran (published on
    # topics.behaviour). Empty: no feedback, each command is credited as
    # performed (read at start).
    behaviour_action: ""
    # Behaviours this robot cannot run (a broken motor, no speaker), as
    # comma-separated action names (e.g. "play_alone,talk"): never commanded,
    # decisions are made among the others; /diagnostics names them (live).
    # A behaviour the layer refuses or aborts three times in a row is
    # reported unavailable too, and asked for ever more rarely.
    unavailable_behaviours: ""
    # Topic names before remapping (-r from:=to also works); relative, so that
    # the node's namespace (-r __ns:=/robot1) moves them.
    topics:
      faces: mini/faces
      light: mini/light
      touch: mini/touch
      agenda: mini/agenda
      action: mini/decision/action
      state: mini/decision/state
      behaviour: mini/decision/behaviour
