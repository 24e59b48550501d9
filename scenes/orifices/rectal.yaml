# Rectal tissue for a transrectal prostate biopsy: the probe through the anal
# sphincter (30 mm of muscle squeezing it) into the rectum, a wider channel held by
# perirectal fat and, anteriorly, by the prostate. J is full and changes strongly
# with the pose (J_xx from -0.1 to -1 over +-20 mm of wrist motion), and the
# insertion point moves by centimetres.
name: rectal
seed: 1
time:
  duration: 60.0
  dt: 0.001
orifice:
  type: rectal
  point: [0.25, 0.17, -0.30]   # the anal verge, robot frame
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]
  # the paper's alpha = 0.5 chases a J that changes this much and can run the passive
  # wrist into its limit; a slower, more robust estimate (the paper's trade-off, §IV-B)
  broyden: {alpha: 0.2, r_eps: 5.0e-4, increment: accumulated}
trials:
  - {name: wrist_z, delta_T: [0, 0, 0.010], controller: {type: wrist}}
  - {name: tip_z, delta_T: [0, 0, 0.010], controller: {type: tip}}
  - {name: tip_x, delta_T: [0.010, 0, 0], controller: {type: tip}}
  - {name: adaptive_z, delta_T: [0, 0, 0.010], controller: {type: adaptive}}
  - {name: adaptive_x, delta_T: [0.010, 0, 0], controller: {type: adaptive}}
# snapshots/<trial>_<t>s.png: the probe through the pelvic ring into the channel's
# spring network (blue compressed, red stretched)
render:
  times: [0, 5, 15]
  width: 640
  height: 480
  camera: {position: [0.60, 0.55, 0.05], look_at: [0.25, 0.18, -0.30], fov: 45}
