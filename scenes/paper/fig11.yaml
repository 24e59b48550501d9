# Paper Fig. 11: the adaptive controller (eq. 6 with Broyden, eqs. 12-14) from the
# hopeless start of Fig. 9, J_hat0 = I, with the paper's alpha = 0.5 and
# r_eps = 0.1 mm and its literal increment rule (consecutive control iterations).
# The error first grows, as in Fig. 9, until the wrist moves faster than r_eps per
# control period; then the estimate corrects itself and the tip converges.
name: fig11
seed: 1
time:
  duration: 20.0
  dt: 0.002
orifice:
  type: jacobian
  jacobian: [[-0.5, 0, 0], [0, 1, 0], [0, 0, -0.5]]
controller:
  type: adaptive
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
  broyden:
    alpha: 0.5
    r_eps: 1.0e-4
    increment: consecutive
trials:
  - name: adaptive
    delta_T: [0.010, 0, 0]
# snapshots/adaptive_<t>s.png: the tip (red) leaves the target (green) first, then
# comes back to it; the trail is yellow
render:
  times: [0, 1.0, 2.5, 20.0]
  width: 640
  height: 480
  camera: {position: [0.50, 0.58, -0.02], look_at: [0.24, 0.17, -0.30], fov: 40}
