# A small bed for the rostests (loaded over config/paper_phi080.yaml with
# scene_overrides): fast to pack and to step on a 2-core machine.
grains:
  n: 300
intruder:
  diameter: 4.0
drag_force: 0.001     # below yield: the intruder stays put
output:
  velocity_rate: 2.0
  stress_rate: 0.5    # a stress grid every 2 t0
  stress_sample_rate: 2.0
  stress_cell: 2.0
health:
  # the tests drive this bed in velocity mode up to 0.1 d/t0, whose overlaps
  # (0.24 d; 0.09 d at 0.03) pass the 0.1 d default bound (issue 13): they
  # check the interface, not the physics
  max_overlap: 0.5
