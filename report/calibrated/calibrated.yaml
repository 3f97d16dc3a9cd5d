# The car and road A that the paper's passive rows of Table 2 imply, fitted by
# `damp-by-wire calibrate-car --out params/cars` (read after params/ by
# `table2 --car calibrated`). Spectral fit residual per cell in calibration.json
# beside this file; the time-domain passive rows are table2's.
quarter_car:
  ros__parameters:
    sprung_mass_kg: 320.44818166353645
    unsprung_mass_kg: 30.000028210202466
    suspension_stiffness_n_per_m: 23919.905721846633
    tyre_stiffness_n_per_m: 249999.99999999895
    tyre_damping_n_s_per_m: 499.9977801777969
road_generator:
  ros__parameters:
    road_a:
      break_wavenumber_cycles_per_m: 0.12908554699449795
      exponent_below_break: 2.0
      exponent_above_break: 1.989997293124512
      min_wavenumber_cycles_per_m: 0.002321195643960176
# The controller's model of the plant: eq 10's k_s is the car's.
controller:
  ros__parameters:
    vsc:
      suspension_stiffness_n_per_m: 23919.905721846633
