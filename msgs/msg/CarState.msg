# Quarter-car state at one exchange step (published by quarter_car), as sensors would give it.
# Displacements are measured from static equilibrium, positive upwards.
# header.stamp is the step's time t_k (sim time in lockstep mode).
std_msgs/Header header

# Exchange step index k (0 at the start of the run).
uint64 step

# Sprung-mass displacement x1 [m] and velocity [m/s].
float64 sprung_displacement_m
float64 sprung_velocity_m_s

# Unsprung-mass displacement x2 [m] and velocity [m/s].
float64 unsprung_displacement_m
float64 unsprung_velocity_m_s

# Absolute accelerations [m/s^2]: the mean over the exchange step that ends at t_k,
# (velocity(t_k) - velocity(t_k - h)) / h, as an accelerometer averaging over its sample
# period reads them (at step 0, the instantaneous value at rest).
float64 sprung_acceleration_m_s2
float64 unsprung_acceleration_m_s2

# Suspension deflection x = x1 - x2 [m] and its rate [m/s].
float64 suspension_deflection_m
float64 suspension_velocity_m_s

# Tyre deflection x2 - z0 [m].
float64 tyre_deflection_m
