# Rectal tissue for a transrectal prostate biopsy: the probe through the anal
# sphincter (30 mm of muscle squeezing it) into the rectum, a wider channel held by
# perirectal fat and, anteriorly, by the prostate. The channel tilts like the
# anorectal junction. J is full and changes with the pose.
name: rectal
seed: 1
time:
  duration: 15.0
  dt: 0.001
orifice:
  type: rectal
  point: [0.25, 0.17, -0.30]   # the anal verge, robot frame
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
trials:
  - {name: wrist_z, delta_T: [0, 0, 0.010], controller: {type: wrist}}
  - {name: tip_z, delta_T: [0, 0, 0.010], controller: {type: tip}}
  - {name: tip_x, delta_T: [0.010, 0, 0], controller: {type: tip}}
  - {name: adaptive_z, delta_T: [0, 0, 0.010], controller: {type: adaptive}}
  - {name: adaptive_x, delta_T: [0.010, 0, 0], controller: {type: adaptive}}
