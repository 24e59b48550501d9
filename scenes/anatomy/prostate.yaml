# A transrectal probe in a pelvis of finite elements:
# the anal canal, then the rectum, through perirectal fat held at the pelvis; anterior
# of the rectum the prostate, a 40 x 35 x 30 mm ellipsoid (22 mL), with an 8 mm lesion
# in its posterior peripheral zone. The mesh (../meshes/prostate.msh, 11 883
# tetrahedra, millimetres) is meshing::prostate_anatomy's; every region's material and
# where it comes from is in docs/anatomy.md. The target is the lesion: a material point
# that the probe moves as it presses the rectal wall towards the prostate.
name: prostate
seed: 1
time:
  duration: 20.0
  dt: 0.001
orifice:
  type: fem
  point: [0.25, 0.22, -0.30]   # the anal verge, robot frame; the channel runs along +y, anterior +z
  fem:
    mesh: ../meshes/prostate.msh
    mesh_unit: mm
    fixed: [1]                 # the pelvis: every face of the block but the perineum's
    wall: [2]                  # the channel's surface
    law: neo_hookean
    modulus: 3250              # the body's (the fat's); each region's below
    poisson: 0.45
    long_term_ratio: 0.5
    creep_time: 5.0
    friction: 0.09
    static_friction: 0.135
    regions:
      - {group: 1, modulus: 3250, poisson: 0.45}      # perirectal fat
      - {group: 2, modulus: 30000, poisson: 0.45}     # anal canal (the sphincters)
      - {group: 3, modulus: 30000, poisson: 0.45}     # rectal wall
      - {group: 4, modulus: 24800, poisson: 0.45}     # prostate, in vivo
      - {group: 5, modulus: 40000, poisson: 0.45}     # lesion, 1.6 times the gland
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]
  broyden: {alpha: 0.2, r_eps: 5.0e-4, increment: accumulated}
# the lesion's centre, carried by its tetrahedron, relative to the target's start
# T0 + delta_T (the tip 80 mm in, sent 5 mm anterior): 5 mm off the midline (+x), 30 mm back
# towards the verge, 19 mm anterior
target: {type: tissue, point: [0.005, -0.030, 0.019]}
metrics:
  tolerance: 1.0e-3
trials:
  - {name: tip, delta_T: [0, 0, 0.005], controller: {type: tip}}
  - {name: adaptive, delta_T: [0, 0, 0.005], controller: {type: adaptive}}
render:
  times: [0, 10, 20]
  width: 640
  height: 480
  camera: {position: [0.40, 0.21, -0.21], look_at: [0.25, 0.265, -0.285], fov: 40}
