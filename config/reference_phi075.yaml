# The reference reading of the paper's scene at phi = 0.75 (Takada et al., EPJ Web Conf. 249, 03033 (2021), Sec. 2).
# The physically weighted reading: bottom friction mu_b m_i g (the m_i the units
# of an acceleration need), exact static friction on a resting grain.  It is the
# model's own default and is validated against LAMMPS, but its yield forces are
# about twice the paper's (docs/VALIDATION.md, "Sensitivity to the unstated
# choices"); config/paper_phi0*.yaml hold the reading that reproduces the paper.
# Reduced units: d = 1 (small grain), m = 1 (small grain), kn = 1.
# Keys the paper gives are marked (paper); the others are our documented defaults
# for what it leaves open (docs/physics.md, README "Scene parameters").
phi: 0.75                 # (paper) area fraction of grains + intruder in the free area
drag_force: 0.025       # F_drag [kn d] (paper's Fig. 6 uses 2.5e-2)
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
  mass_weighted: true   # mu_b m_i g (the paper's Eq. 1 prints mu_b g)
  law: static           # exact static friction on a resting grain (paper silent)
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
