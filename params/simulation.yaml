# Parameters every node reads (the ROS 2 wildcard section).
/**:
  ros__parameters:
    # The exchange step of all blocks, which is the controller's sample period [s].
    # The issue suggests a 1 kHz controller; the paper does not state one.
    control_period_s: 0.001
    # Time before the indices start accumulating [s]. The slowest mode is the body mode,
    # about 1.15 Hz with a damping ratio down to about 0.13 (the MRD at 0 A), so its
    # transient decays with a time constant of about 1 s: 3 s leaves e^-3.
    settle_time_s: 3.0
    # Simulated time of a run [s] (the CLI's --duration-s and the launcher's set it).
    duration_s: 60.0
    # Steps from the car state a command is computed from to the step the damper applies
    # it: 0, the same step (the paper's controller, sampled without delay; Table 2's); 1, a
    # sampled controller with one period of computation delay (the drive holds a zero
    # demand over step 0). The lockstep graph's step is then plant -> damper -> plant,
    # with the controller off the critical path.
    command_delay_steps: 0
