# The damper's stroke at one exchange step (published by quarter_car, read by damper): the
# true relative motion of the damper's two mounts, which no sensor stands between. The
# damper strokes on it. car_state carries what the sensors give of the same motion; the
# two differ only where a sensor effect acts (a delay, a filter, a bias, noise). It is the
# plant's physical channel to the damper, not a measurement: a diagnosis must not read it,
# since no car has a sensor for it.
# header.stamp is the step's time t_k (sim time in lockstep mode).
std_msgs/Header header

# Exchange step index k.
uint64 step

# Suspension deflection x = x1 - x2 at t_k [m] and its rate [m/s].
float64 suspension_deflection_m
float64 suspension_velocity_m_s

# Relative acceleration x'' = x1'' - x2'' [m/s^2]: the mean over the exchange step that
# ends at t_k. The damper extrapolates its stroke over the step from these three.
float64 suspension_acceleration_m_s2
