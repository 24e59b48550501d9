# A transrectal biopsy's moving target: the probe in the rectal channel of
# scenes/orifices/rectal.yaml, and a prostate-like target, a material point of the
# tissue 15 mm anterior of the probe's axis (behind the 12 mm channel's anterior wall
# and its 3 mm layer) and 10 mm back from the tip, tied to its nearest nodes. The tip
# is sent 5 mm anterior: it presses the wall, and the target moves with the tissue
# it displaces, as in biopsy. The target is seen only in the probe's own frame (the
# ultrasound image gives target - T, not T), in a 40 mm box about the tip, at 20 Hz,
# 50 ms late, with 0.2 mm of noise (see docs/estimators-sensors-targets.md
# for these figures). The summary's `tracking` block judges each trial
# against the true target.
name: rectal_prostate
seed: 1
time:
  duration: 20.0
  dt: 0.001
orifice:
  type: rectal
  point: [0.25, 0.17, -0.30]   # the anal verge, robot frame
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]
  broyden: {alpha: 0.2, r_eps: 5.0e-4, increment: accumulated}
sensors:
  target: {frame: probe, fov: {shape: box, half_size: [0.02, 0.02, 0.02]}, rate_hz: 20, latency_s: 0.05, noise_sd: 2.0e-4}
# the material point: relative to the target's start T0 + delta_T = 5 mm anterior of
# the tip, 10 mm more anterior and 10 mm back along the channel
target: {type: tissue, point: [0, -0.010, 0.010], nodes: 4}
metrics:
  tolerance: 1.0e-3
trials:
  - {name: tip, delta_T: [0, 0, 0.005], controller: {type: tip}}
  - {name: broyden, delta_T: [0, 0, 0.005], controller: {type: adaptive}}
  - name: dynamic_broyden
    delta_T: [0, 0, 0.005]
    controller: {type: adaptive, estimator: {type: dynamic_broyden, lambda: 0.99, p0: 1.0e6}}
