# Anchors, aliases and merge keys: one move written once, three controllers. `&move`
# names the first trial's map; `<<: *move` copies its keys into the next trials, and
# the keys written beside it (name, controller) win. See docs/scene-reference.md.
time:
  duration: 20.0
  dt: 0.002
controller:
  J_hat0: [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]   # twice the plant's lateral gain
trials:
  - &move
    name: wrist
    delta_T: [0.010, 0, 0]
    start_offset: [0, 0, 0.002]
    controller: {type: wrist}
  - <<: *move
    name: tip
    controller: {type: tip}
  - <<: *move
    name: adaptive
    controller: {type: adaptive, broyden: {increment: accumulated}}
