# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.004352858304956506
      velocity_scale_m_per_s: 0.005000000000000002
