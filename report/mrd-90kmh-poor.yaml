# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.015324909363114378
      velocity_scale_m_per_s: 0.018300685546249407
