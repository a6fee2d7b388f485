# Coarse-grained stress field of Eq. 4 of the paper (granular_drag docs/physics.md, "Stress and coarse-graining").
# Sign convention: compression positive (r_ij = r_i - r_j, F_ij = force on i from j).
# Units: reduced (d = 1, m = 1, kn = 1); a 2D stress is a force per length, in kn.
# Each contact contributes r_ij,a F_ij,b once (the 1/2 of Eq. 4 with each pair
# counted twice), deposited at the contact point with a normalised Gaussian
# kernel exp(-|x|^2/w^2)/(pi w^2) cut at 3w; the kinetic part m v_a v_b is
# deposited at the particle centre. The grid sum times cell_size^2 equals the
# total virial.
#
# header.stamp: sim time at the end of the averaging window
# header.frame_id: "bed" (lab frame) or the intruder frame when intruder_frame is true
std_msgs/Header header
float64 origin_x          # x of the lower-left corner of cell (0, 0) [d]
float64 origin_y          # y of that corner [d]
float64 cell_size         # cell edge [d]
uint32 nx                 # cells along x
uint32 ny                 # cells along y
float64 kernel_width      # coarse-graining width w [d]
float64 averaging_window  # sim time covered by the average [t0]
uint32 samples            # snapshots averaged
bool intruder_frame       # true: origin is relative to the intruder centre
# Fields, row-major: value of cell (ix, iy) at index iy*nx + ix, cell centre at
# (origin_x + (ix + 0.5) cell_size, origin_y + (iy + 0.5) cell_size). [kn]
float64[] contact_xx
float64[] contact_xy
float64[] contact_yx
float64[] contact_yy
float64[] kinetic_xx
float64[] kinetic_xy
float64[] kinetic_yx
float64[] kinetic_yy
