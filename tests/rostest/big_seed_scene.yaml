# The small rostest bed (small_scene.yaml) with a seed above 2^31
# (tests/rostest/seed.test): XML-RPC integers are 32-bit, so the seed is
# quoted; the node reads the string as a uint64 (README, "Seeds").
grains:
  n: 300
intruder:
  diameter: 4.0
drag_force: 0.001
seed: '3000000000'
output:
  velocity_rate: 2.0
  stress_rate: 0.0
health:
  max_overlap: 0.5
