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
      # alpha(i) = alpha0 + alpha1 i [N] with z dimensionless and |z| <= 1: the yield force.
      # Scaled to the paper's Fig 6 (about 1 kN at 0.6 A, 1.5 Hz) and to the measured MR
      # damper of shared/data/utfsm-mr-damper (about 200 N at 0 A, 1.5 kN at 1 A at
      # 60-80 mm/s); linear in current as in Spencer et al. (1997).
      hysteretic_force_n_at_0a: 100.0
      hysteretic_force_n_per_a: 1000.0
      # c0(i) = c00 + c01 i [N s/m]: the post-yield viscous slope, growing with current as
      # in Spencer et al. (1997); 600 N s/m at 0 A is a soft off-state for comfort.
      viscous_damping_n_s_per_m_at_0a: 600.0
      viscous_damping_n_s_per_m_per_a: 1200.0
      # k0(i) [N/m]: the gas accumulator's stiffness, independent of current.
      stiffness_n_per_m_at_0a: 2000.0
      stiffness_n_per_m_per_a: 0.0
      # f0 [N]: the accumulator's force (about 20 bar on an 11 mm rod).
      gas_force_n: 200.0
      bouc_wen:
        # A = beta + gamma, so |z| <= 1; 1/A = 2 mm of pre-yield stroke, which makes the
        # low-velocity hysteresis visible at the paper's 1.5 Hz bench test.
        a_per_m: 500.0
        beta_per_m: 250.0
        gamma_per_m: 250.0
        # n = 2 (Spencer et al. 1997).
        n: 2.0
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
      # 30 mm pistons [m^2]: with mu and 30 bar the sliding force reaches about 1.5 kN,
      # the MRD's range at 1-2 A.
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
        # Nominal supply pressure [Pa]: 30 bar (the paper's bench test used 10 bar; the car
        # needs the larger force).
        pressure_pa: 3.0e6
        # Fixed-displacement pump, 10 L/min [m^3/s]: at 30 bar it delivers the paper's
        # "about 500 W per damper".
        pump_flow_m3_per_s: 1.667e-4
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
        # constant with the valve above (a test checks it).
        actuator_volume_m3: 6.0e-5
        # Supply line between pump and valve [m^3].
        supply_line_volume_m3: 2.0e-5
        # Relief valve [m^3/(s Pa)]: the whole pump flow passes at 2 bar above cracking.
        relief_gain_m3_per_s_per_pa: 8.335e-10
        # Below 0.01 bar of pressure difference the orifice flow is taken as laminar.
        laminar_transition_pa: 1000.0
