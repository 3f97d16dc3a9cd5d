# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.0005000000000000001
      velocity_scale_m_per_s: 0.00506316156624474
