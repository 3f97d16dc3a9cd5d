# Table 2 cell: the optimised parameters (read after params/).
# A constant input beat the fuzzy VSC on the training seeds: the controller holds it.
# Run it with --controller passive: --damper alone implies the fuzzy law, over this file.
controller:
  ros__parameters:
    law: passive
    passive_current_a: 0.0
    passive_pressure_pa: 360679.774997897
