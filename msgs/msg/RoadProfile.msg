# Road elevation under the tyre at one exchange step (published by road_generator).
# header.stamp is the step's time t_k (sim time in lockstep mode).
std_msgs/Header header

# Exchange step index k (0 at the start of the run).
uint64 step

# Road elevation z0 at t_k [m].
float64 z0_m

# Mean rate of the road over the coming exchange step [m/s]:
# z0(t_k + tau) = z0_m + z0_rate_m_s * tau for 0 <= tau <= h, the profile the plant integrates.
float64 z0_rate_m_s
