# Issue 32's first row: four UAVs carry a 2 kg box, 0.8 x 0.6 x 0.3 m, on wires at its top corners,
# along the paper's circle at 3 m/s (docs/rigid_load.md). Everything else is config/paper.yaml's;
# the formation's azimuths default to the corners' (the wires lean out along the box's diagonals).
name: box
uavs:
  count: 4
load:
  kind: rigid
  mass: 2.0                 # [kg]
  sides: [0.8, 0.6, 0.3]    # [m] along the body's x, y, z; inertia: the solid box's
  attach: top_corners
load_control:                        # the tilt law on a rigid load: the swing damper b = pair_kp e on each
  law: tilt                          # wire's attachment point (docs/rigid_load.md, "Damping the swing")
