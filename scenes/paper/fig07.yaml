# Paper Fig. 7: the simulated plant T = T0 + J (W - W0) with J = diag(-0.5, 1, -0.5)
# (eq. 8, a lever around a fixed point) and a perfect estimate, J_hat = J.
# A 10 mm tip move across the insertion axis. For a linear plant with J_hat = J the
# wrist law (eqs. 3, 5) and the tip law (eq. 6) are the same law: their tip
# trajectories coincide.
name: fig07
seed: 1
time:
  duration: 20.0
  dt: 0.002          # 500 Hz physics and control (see docs/paper.md, Fig. 11)
orifice:
  type: jacobian
  jacobian: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
controller:
  kp: 60             # N/m: low impedance, 10 mm of error pulls with 0.6 N
  ki: 20             # N/(m s)
  kd: 30             # N s/m, the impedance's damping
  J_hat0: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
trials:
  - name: wrist
    delta_T: [0.010, 0, 0]
    controller: {type: wrist}
  - name: tip
    delta_T: [0.010, 0, 0]
    controller: {type: tip}
