# Command from the controller to the damper's drive for one exchange step.
# header.stamp is the step's time t_k (sim time in lockstep mode).
std_msgs/Header header

# Exchange step index k the command was computed for.
uint64 step

# Which field below the damper acts on.
uint8 KIND_NONE = 0
uint8 KIND_CURRENT = 1
uint8 KIND_PRESSURE = 2
uint8 kind

# MRD solenoid current demand, 0 ... i_max [A] (used when kind == KIND_CURRENT).
float64 current_demand_a

# FD actuator pressure demand, 0 ... P_max [Pa] (used when kind == KIND_PRESSURE).
float64 pressure_demand_pa

# The force the control law asked for [N] (crisp VSC: eq 10; NaN when the law has none).
float64 desired_force_n
