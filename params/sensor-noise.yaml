# The sensors of a measured-like run (damp-by-wire make-measured --noise default, and the
# diagnosis benchmark): the standard deviation of white Gaussian noise on each channel.
# Not a node's parameter file: no ROS node reads it.
#
# Accelerometers: a MEMS accelerometer's noise over a 1 kHz band.
acceleration_m_s2: 0.02
# Displacement sensors (LVDT, laser, integrated): 0.05 mm.
displacement_m: 5.0e-5
# Velocity estimates (a displacement differentiated and filtered): 1 mm/s.
velocity_m_s: 1.0e-3
# The damper's load cell: 5 N.
force_n: 5.0
# The coil current sensor: 5 mA.
current_a: 0.005
# Pressure transducers: 0.05 bar.
pressure_pa: 5000.0
# The valve spool's position (an LVDT on the spool): 0.1 um, half a percent of the 20 um
# underlap.
spool_m: 1.0e-7
# The road profile measured under the tyre: as a displacement sensor, and its rate as a
# velocity estimate.
road_m: 5.0e-5
road_rate_m_s: 1.0e-3
