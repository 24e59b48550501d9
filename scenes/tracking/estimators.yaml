# The estimator comparison: every estimator of the adaptive law on the breathing-like
# target behind the foam of breathing.yaml (0.3 mm at 0.25 Hz across the channel, seen
# in a 20 Hz image 50 ms late with 0.3 mm of noise), over 10 noise seeds. Each sweep
# variant is one estimator; each is a campaign of 10 trials whose index keys the
# image's noise (the same 10 noise draws and 10 mm moves for every estimator: common
# random numbers). sweep.csv / sweep.json give, per estimator, the RMS tracking error
# after first convergence (mean over the seeds, sd, 95 % bootstrap interval), the
# worst error, the fraction within tolerance and the mean lag; plots/sweep_tracking.png
# draws it (see docs/estimators-sensors-targets.md, "The estimator comparison").
name: estimators
seed: 1
time:
  duration: 20.0
  dt: 0.001
orifice:
  type: foam
  point: [0.25, 0.20, -0.30]
controller:
  type: adaptive
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]   # a fulcrum guess (paper eq. 16)
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
sensors:
  target: {rate_hz: 20, latency_s: 0.05, noise_sd: 3.0e-4}
target: {type: sine, amplitude: [0.0003, 0.0002, 0], frequency_hz: 0.25}
metrics:
  tolerance: 1.0e-3
output:
  log_dt: 0.02
campaign:
  trials_per_controller: 10   # noise seeds
  controllers: [adaptive]
  distance: 0.010
  start_box: [0, 0, 0]
sweep:
  metric: rms_tracking_error
  variants:
    - {controller.estimator: {type: fixed}}
    - {controller.estimator: {type: broyden}}
    - {controller.estimator: {type: dynamic_broyden, lambda: 0.99}}
    - {controller.estimator: {type: rls, lambda: 0.99}}
    - {controller.estimator: {type: kalman, sigma0: 1.0, R: [[2.0e-7, 0, 0], [0, 2.0e-7, 0], [0, 0, 2.0e-7]], Q: [[1.0e-6, 0, 0], [0, 1.0e-6, 0], [0, 0, 1.0e-6]]}}
