# The controller node: the fuzzified VSC of Table 1 (default), the crisp VSC of eq 10, or a
# constant (passive) command.
controller:
  ros__parameters:
    # passive, vsc or fuzzy; or a classic semi-active law set beside the paper's:
    # skyhook, groundhook, add (acceleration-driven damper) or skyhook_add.
    law: fuzzy
    # The damper it commands: mrd (current), fd (pressure) or passive (no command).
    actuator: mrd
    # BIG of Table 1 for the MRD [A]: the paper's i_max = 2 A.
    max_current_a: 2.0
    # BIG for the FD [Pa]: the supply pressure, the most eq 9 can give.
    max_pressure_pa: 1.0e6
    # The passive law's constant commands [A], [Pa].
    passive_current_a: 0.0
    passive_pressure_pa: 0.0
    vsc:
      # delta of eq 10; the notes' check used 1.5.
      gain_delta: 1.5
      # The controller's k_s [N/m] (the vehicle's value).
      suspension_stiffness_n_per_m: 18000.0
      # The controller's calibration of the damper, used to turn the force of eq 10 into
      # a current or a pressure. They equal the damper's own parameters (damper.yaml);
      # a test keeps the two files in step.
      mrd_force_n_at_0a: 10.0
      mrd_force_n_per_a: 70.0
      mrd_viscous_n_s_per_m_at_0a: 250.0
      mrd_viscous_n_s_per_m_per_a: 750.0
      # mu * pads * piston area [N/Pa].
      fd_force_n_per_pa: 4.949e-4
    fuzzy:
      # Normalisation scales of Fig 9's inputs: |x| = 10 mm and |x'| = 0.1 m/s are fully
      # pos or neg. The Table 2 optimisation replaces them.
      deflection_scale_m: 0.01
      velocity_scale_m_per_s: 0.1
    classic:
      # The classic laws ask for a force, which the vsc calibration above turns into a
      # current or a pressure; a force that is not dissipative is asked as the least input.
      # Skyhook F = c_sky * x1' and groundhook F = -c_gnd * x2' [N s/m].
      skyhook_damping_n_s_per_m: 2500.0
      groundhook_damping_n_s_per_m: 1500.0
      # ADD and skyhook_add: F = c * x' with c hard or soft [N s/m].
      hard_damping_n_s_per_m: 4000.0
      soft_damping_n_s_per_m: 0.0
      # skyhook_add switches as ADD above this body-motion frequency, as skyhook below [Hz].
      mix_crossover_hz: 2.0
