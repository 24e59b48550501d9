# Paper Fig. 8: same plant (J = diag(-0.5, 1, -0.5)), wrong estimate
# J_hat = diag(-1, 1, -1) (eq. 9). The wrist law is open loop at the tip and stops
# at J J_hat^-1 dT = 5 mm: a 5 mm error. The tip law still converges, with the
# transient changed (a higher peak) by the imperfect decoupling.
name: fig08
seed: 1
time:
  duration: 20.0
  dt: 0.002
orifice:
  type: jacobian
  jacobian: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]
trials:
  - name: wrist
    delta_T: [0.010, 0, 0]
    controller: {type: wrist}
  - name: tip
    delta_T: [0.010, 0, 0]
    controller: {type: tip}
