# A fixed insertion point A (a trocar in the abdominal wall): the shaft must pass
# through A, held there by a stiff soft constraint. Locally this is the lever of the
# paper's eq. 7: J = diag(-d/(L-d), 1, -d/(L-d)), d = |T - A| = 0.10 m, L = 0.30 m,
# so J = diag(-0.5, 1, -0.5) - the plant of the paper's simulations, now physical.
name: fulcrum
seed: 1
time:
  duration: 15.0
  dt: 0.001
orifice:
  type: fulcrum
  point: [0.25, 0.20, -0.30]   # A, robot frame
  fulcrum:
    stiffness: 5000            # N/m
    damping: 20                # N s/m
    axial_damping: 5           # N s/m
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]   # the lever model
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
trials:
  - {name: wrist_x, delta_T: [0.010, 0, 0], controller: {type: wrist}}
  - {name: tip_x, delta_T: [0.010, 0, 0], controller: {type: tip}}
  - {name: tip_z, delta_T: [0, 0, -0.010], controller: {type: tip}}
  - {name: adaptive_x, delta_T: [0.010, 0, 0], controller: {type: adaptive, J_hat0: [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]}}
  - {name: adaptive_xz, delta_T: [0.007, 0, 0.007], controller: {type: adaptive, J_hat0: [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]}}
