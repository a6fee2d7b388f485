# The paper's scene at phi = 0.80 (Takada et al., EPJ Web Conf. 249, 03033 (2021), Sec. 2).
# The paper reading: where the paper is silent or ambiguous, the choices that
# reproduce its numbers, found by measurement (scripts/sensitivity.py;
# docs/VALIDATION.md, "Sensitivity to the unstated choices").  One differs from
# the reference reading (config/reference_phi0*.yaml):
#   bottom.mass_weighted: false  Eq. 1 as printed, "- mu_b g u_i" with no m_i:
#                                the plate's force is mu_b g on every grain.
#   bottom.law: static           kept: a resting grain is held exactly.  The
#                                regularised law (v/max(|v|, v_reg)) matches the
#                                paper's V^2-law intercepts too, but it makes the
#                                intruder creep at V ~ 0.5 F below any threshold
#                                (measured), against the paper's "the object
#                                cannot move for F < F_Y".
# With it the yield forces of 3000 t0 runs agree with the paper's within
# 2 sigma (stopping: 0.0095 and 0.0203 against 0.011 and 0.018); at phi =
# 0.80 the threshold rises in longer runs (0.024 in 10^4 t0, 0.026 in
# 3x10^4: docs/VALIDATION.md, "Run length").
# Reduced units: d = 1 (small grain), m = 1 (small grain), kn = 1.
# Keys the paper gives are marked (paper); the others are our documented defaults
# for what it leaves open (docs/physics.md, README "Scene parameters").
phi: 0.80                 # (paper) area fraction of grains + intruder in the free area
drag_force: 0.035       # F_drag [kn d].  The paper's Fig. 6 uses 0.025 = 1.39 F_Y (its F_Y = 0.018); here
                        # F_Y from rest is 0.0225 +- 0.0025 (docs/VALIDATION.md; 0.026 over the sensitivity
                        # table's 2 seeds), so 0.025 sits on the threshold and the intruder stops
                        # after ~2000 t0: 0.035 = 1.56 F_Y (1.35 x 0.026) keeps the paper's
                        # F/F_Y and its moving regime (mean_speed 1.5e-2; its drops at phi 0.80: docs/VALIDATION.md).
seed: 1
dt_fraction: 0.04       # dt = t_c/25 of the small-small pair: the cheapest setting within tolerance (docs/PERFORMANCE.md, "Run time against error")
grains:
  n: 2000               # (paper)
  size_ratio: 1.4       # (paper)
  small_fraction: 0.5   # equal numbers (paper silent)
intruder:
  diameter: 10.0        # (paper) D = 10 d
  mass: auto            # (paper) (D/d)^2 m
contact:
  kn: 1.0               # (paper) unit of force
  kt: 1.0               # (paper) kt = kn
  e_n: 0.8              # small-small restitution (paper silent); eta_n derived
  eta_n: auto
  eta_t: auto           # (paper) eta_t = eta_n
  mu: 0.3               # (paper)
bottom:
  mu_b: 0.3             # (paper)
  g: 1.0e-4             # (paper) [kn d / m]
  mass_weighted: false  # (paper, Eq. 1 as printed) mu_b g per grain
  law: static           # exact static friction on a resting grain (paper silent; measured: see above)
box:
  aspect: 1.0           # Lx/Ly (paper silent)
walls:
  diameter: 1.0         # small fixed particles (paper); size and spacing silent
  spacing: 1.0          # touching
neighbor:
  skin: 0.3
drive:
  mode: force
  velocity: 0.0
run:
  time: 2000.0          # [t0]
  transient: auto
output:
  velocity_rate: 2.0    # intruder topics per t0
  stress_rate: 0.02     # one averaged stress grid per 50 t0
  stress_sample_rate: 1.0
  stress_cell: 1.0
  kernel_width: 2.0     # (paper) coarse-graining scale 2 d
  surface_bins: 36
  ledger: true
