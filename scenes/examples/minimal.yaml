# The smallest useful scene: the paper's kinematic plant (the default orifice), the
# default tip controller, one 10 mm move of the tip across the insertion axis.
# Every key left out takes its default (see docs/scene-reference.md).
time:
  duration: 10.0     # s
trials:
  - name: move_x
    delta_T: [0.010, 0, 0]   # m, the tip's commanded displacement
