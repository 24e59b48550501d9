# The paper's in-vitro phantom (§V) as a continuum: the foam.yaml scene's jaw, channel
# and material, the foam meshed into linear tetrahedra (2.5 mm at the channel's wall,
# coarser towards the jaw that holds it), quasi-static and viscoelastic, the probe's
# contact and friction as constraints. The same trials as foam.yaml, for the network
# against the continuum (see docs/orifices.md).
name: foam_fem
seed: 1
time:
  duration: 25.0
  dt: 0.001
orifice:
  type: fem
  point: [0.25, 0.20, -0.30]   # the band's near face, robot frame; the band runs along +y
  fem: {element_size: 0.0025}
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
# the mesh's surface edges blue when compressed, red when stretched
render:
  times: [0, 5, 15]
  width: 640
  height: 480
  camera: {position: [0.52, 0.50, 0.02], look_at: [0.25, 0.20, -0.30], fov: 40}
