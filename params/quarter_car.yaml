# The quarter car of eq 11. The paper says only "a typical saloon car"; these values sit
# inside the ranges that shared/docs/paper-notes.md quotes from the literature
# (m1 250-350 kg, m2 30-50 kg, k_s 15-25 kN/m, k_t 150-250 kN/m). Why these, in
# docs/model-choices.md.
quarter_car:
  ros__parameters:
    # Sprung mass per corner [kg]: a loaded mid-size saloon of about 1.4 t, less the
    # unsprung masses, over four corners.
    sprung_mass_kg: 320.0
    # Unsprung mass per corner [kg]: wheel, tyre, hub, brake and part of the links of a
    # light-alloy corner (the low end of the 30-50 kg range).
    unsprung_mass_kg: 32.0
    # Suspension wheel rate k_s [N/m]: with the tyre in series it puts the body mode at
    # 1.15 Hz, at the comfort end of the 1.0-1.5 Hz usual for saloons.
    suspension_stiffness_n_per_m: 18000.0
    # Tyre vertical stiffness k_t [N/m]: a passenger tyre at road pressure (the top of the
    # 150-250 kN/m range); it puts the wheel-hop mode near 14.6 Hz.
    tyre_stiffness_n_per_m: 250000.0
    # Tyre damping c2 [N s/m]: missing from the paper's notation list; a rolling tyre's
    # equivalent viscous damping is of the order of a few hundred N s/m.
    tyre_damping_n_s_per_m: 300.0
    # RK4 sub-steps per exchange step: 10 gives a 0.1 ms step at 1 kHz exchange; halving
    # it changes the indices by far less than 0.1 % (see the convergence test).
    integration_substeps: 10
