# The paper's in-vitro phantom as a continuum on a mesh file: foam_fem.yaml's channel at
# h = 5 mm written as a user's Gmsh mesh would hold it (../meshes/foam_channel.msh: volume group
# 1 "foam", surface groups 1 "jaw" and 2 "channel wall"), so that this scene gives
# foam_fem.yaml's answers at element_size 0.005. A start for a mesh of one's own: the
# nodes in the robot frame, the held and the touched surfaces named by their groups
# (see docs/orifices.md).
name: foam_fem_mesh
seed: 1
time:
  duration: 25.0
  dt: 0.001
orifice:
  type: fem
  point: [0.25, 0.20, -0.30]   # the channel's entry, robot frame; the channel runs along +y
  fem:
    mesh: ../meshes/foam_channel.msh
    fixed: [1]                 # the jaw
    wall: [2]                  # the channel's wall
controller:
  kp: 60
  ki: 20
  kd: 30
  J_hat0: [[-1.2, 0, 0], [0, 1, 0], [0, 0, -1.2]]   # a fulcrum guess (paper eq. 16)
  broyden: {alpha: 0.5, r_eps: 1.0e-4, increment: accumulated}
trials:
  - {name: tip_x, delta_T: [0.010, 0, 0], controller: {type: tip}}
  - {name: adaptive_x, delta_T: [0.010, 0, 0], controller: {type: adaptive}}
# snapshots/<trial>_<t>s.png: the mesh's surface edges blue when compressed, red when
# stretched (a user's mesh has no built-in body: its surface is what is drawn)
render:
  times: [0, 5, 15]
  width: 640
  height: 480
  camera: {position: [0.52, 0.50, 0.02], look_at: [0.25, 0.20, -0.30], fov: 40}
