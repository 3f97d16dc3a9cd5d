# The ROS graph's runtime settings, read by every node (keys under graph.). The physics
# and the in-process runner do not read them.
/**:
  ros__parameters:
    graph:
      # lockstep (sim time, one exchange step at a time, deterministic) or realtime
      # (wall-clock timers, as deployed).
      mode: lockstep
      # How long a node waits at start for the readers and writers it needs [s].
      start_timeout_s: 30.0
      # Lockstep: how long a node waits for one step's input before it fails [s].
      step_timeout_s: 10.0
      # After its last step a node stays up until SIGTERM or this long [s], so that the
      # readers still catching up get its last messages (the launcher stops it earlier).
      linger_s: 30.0
      # Readers of car_state the plant waits for before step 0: controller, damper, monitor.
      state_readers: 3
      # Readers of damper_state the damper waits for before its first output: plant, monitor.
      damper_state_readers: 2
      # Road samples published ahead of the plant (the profile is fixed in advance).
      road_lead_steps: 100
      # Where the monitor writes indices.json and the plant latency.json (empty: nowhere).
      result_dir: ""
