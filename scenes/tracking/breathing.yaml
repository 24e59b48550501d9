# A target behind the foam phantom that moves with breathing, seen in a 20 Hz image
# 50 ms late with 0.3 mm of noise (see docs/estimators-sensors-targets.md for where
# these figures come from). The tip comes from the encoders. Each trial first moves
# 10 mm across the channel, then follows the target; the summary's `tracking` block
# judges it against the true target.
name: breathing
seed: 1
time:
  duration: 20.0
  dt: 0.001
orifice:
  type: foam
  point: [0.25, 0.20, -0.30]
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]   # a fulcrum guess (paper eq. 16)
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
sensors:
  target: {rate_hz: 20, latency_s: 0.05, noise_sd: 3.0e-4}
# breathing: 0.3 mm at 0.25 Hz across the channel, 0.2 mm along it
target: {type: sine, amplitude: [0.0003, 0.0002, 0], frequency_hz: 0.25}
metrics:
  tolerance: 1.0e-3
trials:
  - {name: tip, delta_T: [0.010, 0, 0], controller: {type: tip}}
  - {name: broyden, delta_T: [0.010, 0, 0], controller: {type: adaptive}}
  - name: rls
    delta_T: [0.010, 0, 0]
    controller: {type: adaptive, estimator: {type: rls, lambda: 0.99}}
  - name: kalman
    delta_T: [0.010, 0, 0]
    controller: {type: adaptive, estimator: {type: kalman, sigma0: 1.0, R: [[2.0e-7, 0, 0], [0, 2.0e-7, 0], [0, 0, 2.0e-7]], Q: [[1.0e-6, 0, 0], [0, 1.0e-6, 0], [0, 0, 1.0e-6]]}}
  # the stressing case: millimetres at 0.5 Hz, with the target's velocity fed forward
  - name: broyden_stress_ff
    delta_T: [0.010, 0, 0]
    controller: {type: adaptive}
    target: {type: sine, amplitude: [0.002, 0, 0.001], frequency_hz: 0.5, feed_forward: true}
  - name: broyden_stress
    delta_T: [0.010, 0, 0]
    controller: {type: adaptive}
    target: {type: sine, amplitude: [0.002, 0, 0.001], frequency_hz: 0.5}
