# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.00411262232500117
      velocity_scale_m_per_s: 0.019495297899620203
