# The paper's in-vitro experiment (§V, Figs. 13-15): the probe through the foam
# clamping jaw; 20 trials per controller, each from a different initial tip position
# over the foam's workspace (W offsets drawn from the seed within +-10 mm), each a
# 20 mm move across the insertion axis (direction drawn from the seed). The tip law
# keeps the fulcrum guess J_hat = diag(-1.2, 1, -1.2) of eq. 16; the adaptive law
# starts from it. Low gains: rise times of seconds.
name: experiment
seed: 2024
time:
  duration: 40.0
  dt: 0.001
  settle: {max: 5.0}   # until rest (see docs/orifices.md), at most 5 s
orifice:
  type: foam
  point: [0.25, 0.20, -0.30]
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]
  broyden:
    alpha: 0.5
    r_eps: 1.0e-4
    # at 1 kHz the paper's consecutive rule needs the wrist to move 0.1 mm per
    # millisecond (10 cm/s) before it learns anything, which a low-impedance 20 mm
    # move never does: the estimate would stay J_hat0 (docs/paper.md, Fig. 11)
    increment: accumulated
output:
  log_dt: 0.02
campaign:
  trials_per_controller: 20
  controllers: [tip, adaptive]
  distance: 0.020
  start_box: [0.010, 0.010, 0.010]
