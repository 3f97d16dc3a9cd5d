# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.007233290881725421
      velocity_scale_m_per_s: 0.012227309702131867
