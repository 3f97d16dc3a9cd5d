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
      # Readers of car_state the plant waits for before step 0: the controller (the launcher
      # sets 0 when recorded commands stand in for it). The damper reads damper_stroke, the
      # car's true motion, which the plant waits for one reader of.
      state_readers: 1
      # Road samples published ahead of the plant (the profile is fixed in advance).
      road_lead_steps: 100
      # The largest damper force the plant accepts, as a multiple of the damper's capacity:
      # its force at its largest input (2 A; the supply pressure) at the plant's suspension
      # velocity, or at 1 m/s if slower [-]. The plant reads the damper's parameters from
      # the same files (and `-p damper:key:=value` overrides, which the launcher passes).
      damper_force_bound_multiple: 4.0
      # Lockstep: the plant publishes /clock every this many steps (1: every step; at most
      # road_lead_steps, since the road paces on it). 10 spares the graph a message per step
      # and gives ROS tools a 100 Hz sim clock (scripts/bench-graph.sh measures both).
      clock_period_steps: 1
      # Lockstep: steps in the middle of the run that every node stamps on the monotonic
      # clock (receipts and publishes) into RESULT_DIR/NODE.trace.csv, for the step
      # breakdown of scripts/bench-graph.sh (0: none).
      trace_steps: 0
      # Where the plant writes indices.json (and in real time latency.json) at the end of a
      # run (empty: nowhere).
      result_dir: ""
