# Identified by `damp-by-wire identify --model mrd --data /tmp/review456/bad --json` (seed 1).
# Data: shared/data/utfsm-mr-damper (M. Quiroz 2022, DanielMaurelE/vRTHS_AMBC_MRdamper, MIT licence).
# Rule `current`: train `kind=sine,current_a=0|0.5|1`, validate `kind=sine,current_a=0.25|0.75`.
# Validation NRMSE: worst 0.236 (5mm3Hz0x25A), median 0.168, over 12 tests.
# Only the keys the fit changes; read it after the project's files (simulate --params FILE).
# gas_force_n is not written: the published forces have their mean removed.
damper:
  ros__parameters:
    mrd:
      # alpha0 [N]: yield force at 0 A (|z| <= 1). fitted, standard error 3.9580e0 N.
      hysteretic_force_n_at_0a: 92.97765054218964
      # alpha1 [N/A]: its growth with current. fitted, standard error 2.5042e1 N/A.
      hysteretic_force_n_per_a: 729.7486901035817
      # c00 [N s/m]: post-yield viscous slope at 0 A. fitted, standard error 9.8683e1 N s/m.
      viscous_damping_n_s_per_m_at_0a: 1551.8297978665362
      # c01 [N s/(m A)]: its growth with current. fitted, standard error 6.1511e2 N s/(m A).
      viscous_damping_n_s_per_m_per_a: 8903.325218583817
      # k00 [N/m]. fitted, standard error 1.7227e2 N/m.
      stiffness_n_per_m_at_0a: 664.4051873652326
      # k01 [N/(m A)]. fitted, standard error 1.0817e3 N/(m A).
      stiffness_n_per_m_per_a: 57.889441447216086
      bouc_wen:
        # A [1/m] = beta + gamma, so |z| <= 1; 1/A is the pre-yield stroke. fitted, standard error 6.4145e2 1/m.
        a_per_m: 6850.068082537004
        # beta [1/m]. fitted, standard error 6.4145e2 1/m.
        beta_per_m: -6850.068082537004
        # gamma [1/m]. fitted, standard error 1.2829e3 1/m.
        gamma_per_m: 13700.136165074007
        # n [-]. fitted, on a bound: no standard error.
        n: 1.0
