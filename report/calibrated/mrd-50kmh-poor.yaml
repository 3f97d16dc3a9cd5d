# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.008193181271477345
      velocity_scale_m_per_s: 0.009603843757012185
