# The small rostest bed pushed hard against a tight overlap bound, so the
# engine's health guard stops it within a few t0 (tests/rostest/health.test).
grains:
  n: 300
intruder:
  diameter: 4.0
drag_force: 0.1       # the largest the scene accepts (0.5 before issue 13)
health:
  max_overlap: 0.005
output:
  velocity_rate: 2.0
  stress_rate: 0.0
