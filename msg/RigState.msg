# The intruder at the end of a lockstep call (frame bed, sim time in the reply).
float64 x       # [d], unwrapped (distance travelled)
float64 y       # [d]
float64 theta   # rotation angle [rad], counter-clockwise, the spin integrated since the packing (display and control only)
float64 vx      # [d/t0]
float64 vy      # [d/t0]
float64 w       # spin [1/t0]
float64 fx      # load cell: force of the grains on the intruder [kn d] (drag = -fx)
float64 fy      # [kn d]
float64 torque  # [kn d^2]
string mode     # the drive at the end: force, velocity or held
float64 command # its value: force [kn d] or velocity [d/t0]
