# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.007581175955180905
      velocity_scale_m_per_s: 0.007035854792457805
