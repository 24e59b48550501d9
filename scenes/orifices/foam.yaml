# The paper's in-vitro phantom (§V): a clamping jaw covered with ~2 cm of foam, the
# probe through it. A spring network: 5 rings across the band, 8 nodes each on the
# channel wall and in the foam, anchored to the jaw. The probe's instantaneous
# centre of rotation is not fixed: it moves within the band with the load.
name: foam
seed: 1
time:
  duration: 25.0
  dt: 0.001
orifice:
  type: foam
  point: [0.25, 0.20, -0.30]   # the band's near face, robot frame; the band runs along +y
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]   # a fulcrum guess (paper eq. 16)
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
trials:
  - {name: wrist_x, delta_T: [0.010, 0, 0], controller: {type: wrist}}
  - {name: tip_x, delta_T: [0.010, 0, 0], controller: {type: tip}}
  - {name: tip_z, delta_T: [0, 0, 0.010], controller: {type: tip}}
  - {name: adaptive_x, delta_T: [0.010, 0, 0], controller: {type: adaptive}}
  - {name: adaptive_z, delta_T: [0, 0, 0.010], controller: {type: adaptive}}
# snapshots/<trial>_<t>s.png: the probe through the jaw, seen from beyond the tip;
# springs blue when compressed, red when stretched
render:
  times: [0, 5, 15]
  width: 640
  height: 480
  camera: {position: [0.52, 0.50, 0.02], look_at: [0.25, 0.20, -0.30], fov: 40}
