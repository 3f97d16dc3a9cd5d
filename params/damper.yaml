# The damper node: the passive damper, the MRD of eq 1-2 or the FD of eq 3-4, each with
# its drive. Where the paper gives a number it is quoted; the rest are choices explained
# beside them and in docs/model-choices.md.
damper:
  ros__parameters:
    # passive, mrd or fd.
    damper_type: mrd
    # RK4 sub-steps per exchange step (0.1 ms at 1 kHz exchange).
    integration_substeps: 10
    passive:
      # Linear damping coefficient c [N s/m]; the Table 2 optimisation replaces it.
      damping_n_s_per_m: 1500.0
    mrd:
      # alpha(i) = alpha0 + alpha1 i [N] (z dimensionless): the yield force; c0(i) = c00 + c01 i
      # [N s/m]: the post-yield viscous slope; both linear in current as in Spencer et al.
      # (1997). Sized for this car, not for a test rig: at the fuzzy controller's mid current
      # (1 A) the damper is close to the comfort-optimal passive damper (about 1 kN s/m),
      # at 0 A soft (250 N s/m) and at 2 A stiff (1.75 kN s/m), with the yield force a small
      # part of the force, in the proportion of the measured MR damper's fit
      # (damp-by-wire identify on data/utfsm-mr-damper: c0/alpha about 12 s/m). The paper's
      # Fig 6 scale (about 1 kN at 0.6 A) over-damps this car at the controller's mid
      # current; see docs/model-choices.md.
      hysteretic_force_n_at_0a: 10.0
      hysteretic_force_n_per_a: 70.0
      viscous_damping_n_s_per_m_at_0a: 250.0
      viscous_damping_n_s_per_m_per_a: 750.0
      # k0(i) [N/m]: the gas accumulator's stiffness, independent of current.
      stiffness_n_per_m_at_0a: 2000.0
      stiffness_n_per_m_per_a: 0.0
      # f0 [N]: the accumulator's force (about 20 bar on an 11 mm rod).
      gas_force_n: 200.0
      bouc_wen:
        # The shape identified from the measured MR damper (damp-by-wire identify --model
        # mrd, current rule): A = 6850 /m (0.146 mm of pre-yield stroke), beta = -A,
        # gamma = 2A (so A = beta + gamma and |z| <= 1), n = 1. Stable with RK4 at 0.1 ms up
        # to about 1.3 m/s of stroke velocity (h * 3A * v <= 2.78). That fit compared the
        # model with the publishers' smoothed force unsmoothed; passing the model through
        # the same filter (as identify now does) gives A = 8180 /m (0.122 mm), beta = -A,
        # n = 1. Kept at 6850 /m here until the Table 2 report is regenerated with it: at
        # 8180 /m the stability limit falls to about 1.1 m/s.
        a_per_m: 6850.0
        beta_per_m: -6850.0
        gamma_per_m: 13700.0
        n: 1.0
      # The paper: first order, 10 ms (Carlson et al. 1996).
      coil_time_constant_s: 0.010
      # The paper: a 12 V, 2 A supply (24 W); i_max = 2 A.
      max_current_a: 2.0
      supply_voltage_v: 12.0
    fd:
      # Pad on steel, dry: an organic brake-pad friction material.
      friction_coefficient: 0.35
      # Two diametrically opposed pistons carry the pads (the paper's Fig 2).
      pad_count: 2
      # 30 mm pistons [m^2]: with mu and the 10 bar supply the sliding force reaches about
      # 0.5 kN, which is what this car can use: more friction locks the suspension.
      pad_piston_area_m2: 7.07e-4
      bouc_wen:
        # A = beta + gamma, |z| <= 1; 1/A = 0.5 mm of pre-sliding stroke (pad and
        # mounting-bush compliance); n = 1, the softest transition into sliding.
        a_per_m: 2000.0
        beta_per_m: 1000.0
        gamma_per_m: 1000.0
        n: 1.0
      # linearised or nonlinear.
      drive: linearised
      supply:
        # Nominal supply pressure [Pa]: the paper's 10 bar (its bench test).
        pressure_pa: 1.0e6
        # Fixed-displacement pump, 30 L/min [m^3/s]: at 10 bar it delivers the paper's
        # "about 500 W per damper".
        pump_flow_m3_per_s: 5.0e-4
      valve:
        # Bore D [m] and underlap u [m] of a small proportional valve.
        bore_diameter_m: 0.005
        underlap_m: 2.0e-5
        # A sharp-edged orifice (Merritt 1967).
        discharge_coefficient: 0.61
        # The paper: spool second order, 105 Hz, damping ratio 0.60.
        spool_natural_frequency_hz: 105.0
        spool_damping_ratio: 0.60
      linearised:
        # The paper: hydraulics first order, 40 ms.
        time_constant_s: 0.040
      nonlinear:
        # Mineral hydraulic oil [kg/m^3].
        oil_density_kg_per_m3: 870.0
        # Effective bulk modulus of oil in flexible hose with some entrained air [Pa],
        # well below pure oil's 1.4-1.7 GPa (Merritt 1967).
        bulk_modulus_pa: 2.0e8
        # Actuator chamber and the line through the rod [m^3]: chosen so that the
        # nonlinear actuator node linearised at mid-spool has the paper's 40 ms time
        # constant with the valve above at 10 bar (a test checks it).
        actuator_volume_m3: 1.04e-4
        # Supply line between pump and valve [m^3].
        supply_line_volume_m3: 2.0e-5
        # Relief valve [m^3/(s Pa)]: the whole pump flow passes at 2 bar above cracking.
        relief_gain_m3_per_s_per_pa: 2.5e-9
        # Below 0.01 bar of pressure difference the orifice flow is taken as laminar.
        laminar_transition_pa: 1000.0
