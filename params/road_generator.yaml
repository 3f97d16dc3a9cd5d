# The road profiles of the paper (section 5). Road B is the "poor" road and road A the
# "good" one: see docs/model-choices.md for the evidence.
road_generator:
  ros__parameters:
    # A (good), B (poor), sine, or an ISO 8608 class iso8608:A ... iso8608:H.
    profile: B
    # Vehicle speed [km/h] (the paper: 50 and 90).
    speed_kmh: 50.0
    # Seed of the road's random numbers (ChaCha20): the same seed gives the same profile.
    seed: 1
    # Road A, eq 13-14: G(f) = (C/v)(f0/f)^n_j, f0 = v n0.
    road_a:
      # C of eq 13 [m^3]: the paper's 2e-5, the spatial PSD at n0. With n0 at the ISO 8608
      # reference wavenumber this lies in ISO class A (below 32e-6); the waviness-2 line
      # fitted over ISO 8608's band gives 2.7e-5, class A too (docs/model-choices.md).
      roughness_coefficient_m3: 2.0e-5
      # n0 [cycles/m]: the ISO 8608 reference wavenumber 0.1 cycles/m (wavelength 10 m).
      break_wavenumber_cycles_per_m: 0.1
      # n1, below the break: 2, the ISO 8608 exponent (the paper: 2 >= n1 > n2 > 1).
      exponent_below_break: 2.0
      # n2, above the break: 1.7, between the paper's bounds; it sets how fast the
      # roughness falls with speed (the passive comfort index grows as v^((n2-1)/2)).
      exponent_above_break: 1.7
      # Lowest wavenumber [cycles/m] (wavelength 714 m): with C, n0 and n1 above, the
      # paper's r.m.s. of 0.012 m needs the band to reach this far (checked by a test).
      min_wavenumber_cycles_per_m: 0.0014
      # Highest wavenumber [cycles/m] (wavelength 0.2 m): 125 Hz at 90 km/h, far above
      # the wheel-hop mode and below the tyre's contact-patch filtering.
      max_wavenumber_cycles_per_m: 5.0
      # Harmonic spacing [cycles/m] (3570 harmonics, each jittered within its cell).
      wavenumber_step_cycles_per_m: 0.0014
    # Road B, eq 15 corrected (16 pi^2 a^2 f^2 in the denominator).
    road_b:
      # sigma [m]: the paper's 0.012 m.
      rms_m: 0.012
      # a [1/m]: the paper's 0.22.
      decay_per_m: 0.22
      # b [1/m]: the paper's 0.44.
      oscillation_per_m: 0.44
    # A single sinusoid, for frequency-response and bench tests.
    sine:
      amplitude_m: 0.005
      frequency_hz: 1.5
    # ISO 8608 roads (profile iso8608:X): G_d(n) = G_d(n0) (n/n0)^-2, n0 = 0.1 cycles/m,
    # G_d(n0) = 16e-6 m^3 for class A and four times more per class (B 64e-6, C 256e-6,
    # ...), made as road A is. The band: from ISO 8608's lowest classifying wavenumber
    # (wavelength 91 m) to road A's highest (0.2 m).
    iso8608:
      min_wavenumber_cycles_per_m: 0.011
      max_wavenumber_cycles_per_m: 5.0
      # Harmonic spacing [cycles/m] (3560 harmonics), as road A's.
      wavenumber_step_cycles_per_m: 0.0014
