# Damper force and drive state for one exchange step (published by damper).
# header.stamp is the stamp of the damper_stroke the record was computed from (its t_k:
# sim time in lockstep mode, the plant's wall clock in real time).
std_msgs/Header header

# Exchange step index k: the step of the damper_stroke the force was computed from. In
# lockstep, the step the damper advanced over; in real time, the newest stroke the damper
# held at its tick (the plant applies the record over a later step, the latest that has
# arrived: a bag reader pairs the two by arrival for the plant and by this step for the
# damper).
uint64 step

uint8 KIND_PASSIVE = 0
uint8 KIND_MRD = 1
uint8 KIND_FD = 2
uint8 kind

# Mean damper force over the step [t_k, t_k + h] [N], positive when it pulls the sprung
# mass down (the sign of eq 11), including static_force_n.
float64 force_n

# The part of force_n that is balanced at static equilibrium (the MRD gas-accumulator
# force f0 of eq 1) [N]; the plant applies force_n - static_force_n.
float64 static_force_n

# Bouc-Wen evolutionary variable z at t_k, the start of the step (dimensionless, |z| <= 1
# for the project's parameters; 0 for the passive damper; NaN where nothing measures it,
# as in a rig's or make-measured's bag).
float64 hysteresis_z

# MRD solenoid current at t_k [A] (0 for other dampers).
float64 current_a

# FD valve spool position at t_k [m] (0 for other dampers).
float64 spool_position_m

# FD actuator pressure P_A and supply pressure P_s at t_k [Pa].
float64 actuator_pressure_pa
float64 supply_pressure_pa

# Mean drive power over the step [W]: MRD electrical (the coil driver's draw from its
# supply), FD hydraulic (supply pressure P_s times the pump's flow).
float64 drive_power_w

# The command the drive answered over the step: the step of the car state the controller
# computed it from (the command's own `step`) and that car state's stamp. In lockstep
# step - simulation.command_delay_steps; in real time the newest command the damper held.
# Before the first command (the idle demand): step and header.stamp. The plant measures
# the real-time loop latency (car state -> command -> damper state back at the plant)
# with command_stamp.
uint64 command_step
builtin_interfaces/Time command_stamp
