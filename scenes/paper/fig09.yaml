# Paper Fig. 9: J_hat = I (eq. 10) assumes the tissue keeps the instrument's
# orientation while the plant pivots (J = diag(-0.5, 1, -0.5)): the lateral loops
# get a positive feedback and the tip law diverges. The trial stops when the error
# passes the divergence threshold (max(50 mm, 5 |dT|)).
name: fig09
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
  J_hat0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
trials:
  - name: tip
    delta_T: [0.010, 0, 0]
    controller: {type: tip}
