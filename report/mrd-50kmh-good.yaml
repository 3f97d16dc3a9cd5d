# Table 2 cell: the optimised parameters (read after params/).
controller:
  ros__parameters:
    fuzzy:
      deflection_scale_m: 0.008887932844898317
      velocity_scale_m_per_s: 0.0064226967668535705
