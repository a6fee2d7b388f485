# Radial stress on the intruder surface, sigma_rr(D/2, theta) (Eq. 5 of the paper):
# the inward radial component of the grains' contact forces on the intruder,
# binned by the polar angle of the contact point and divided by the bin's arc
# length (D/2) dtheta, averaged over the window. Compression positive.
# theta is measured from +x (the drag direction), in (-pi, pi].
std_msgs/Header header
float64 intruder_diameter  # D [d]
float64 averaging_window   # sim time covered by the average [t0]
uint32 samples             # snapshots averaged
float64[] theta            # bin centres [rad]
float64[] sigma_rr         # [kn]
