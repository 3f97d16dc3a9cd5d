# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.007711958420399079
      velocity_scale_m_per_s: 0.005000000000000002
