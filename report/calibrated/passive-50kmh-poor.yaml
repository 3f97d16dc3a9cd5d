# Table 2 cell: the optimised parameters (read after params/).
damper:
  ros__parameters:
    passive:
      damping_n_s_per_m: 1629.764334859569
