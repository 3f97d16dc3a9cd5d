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
      # Lockstep: how long a node waits for one step's input before it fails [s]; for step 0,
      # which ends the start, start_timeout_s.
      step_timeout_s: 10.0
      # After its last step a node stays up until SIGTERM or this long [s], so that readers
      # still catching up (probes, recorders) can have its last messages repaired.
      linger_s: 1.0
      # Readers beyond the graph's own (rclpy probes, a recorder) that every publisher waits
      # for before its first message, so that they miss nothing.
      observers: 0
      # Readers of /clock the plant waits for before step 0: the nodes that pace on it (the
      # road generator; a player pacing on /clock). The launcher sets it from the graph it
      # starts; an outside road that does not read /clock needs 0.
      clock_readers: 1
      # Readers of car_state the plant waits for before step 0: the controller and the
      # damper (the launcher sets 1 when recorded commands stand in for the controller).
      state_readers: 2
      # Road samples published ahead of the plant (the profile is fixed in advance).
      road_lead_steps: 100
      # Where the plant writes indices.json (and in real time latency.json) at the end of a
      # run (empty: nowhere).
      result_dir: ""
