# A drive command carried by a lockstep call (Step, Advance): applied on the
# rig's sim thread at the step boundary before the call's first step.
uint8 KEEP=0      # no command: the drive stays as it is
uint8 FORCE=1     # force mode, value = F_drag along +x [kn d], |value| <= ~max_drag_force
uint8 VELOCITY=2  # velocity mode, value = v_x [d/t0], |value| <= ~max_drag_velocity
uint8 HELD=3      # the intruder held in place (value ignored)
uint8 mode
float64 value
