# Issue 32's second row: three UAVs carry a 1.5 kg triangular plate (equilateral, 1 m sides, 2 cm
# thick) on wires at its corners, along the paper's circle at 3 m/s (docs/rigid_load.md). Its box
# (the shape for contact and drag, centred on the centre of mass) is the smallest that holds the
# triangle about its centroid; the inertia is the thin triangle's about the centroid, m a^2 / 24
# about the in-plane axes and m a^2 / 12 about the normal.
name: plate
uavs:
  count: 3
load:
  kind: rigid
  mass: 1.5                          # [kg]
  sides: [1.155, 1.0, 0.02]          # [m]
  inertia: [0.0625, 0.0625, 0.125]   # [kg m^2]
  attach:                            # [m] the corners, on the top face, the centroid at the origin
    - [0.5773503, 0.0, -0.01]
    - [-0.2886751, 0.5, -0.01]
    - [-0.2886751, -0.5, -0.01]
load_control:                        # the tilt law on a rigid load: the swing damper b = pair_kp e on each
  law: tilt                          # wire's attachment point (docs/rigid_load.md, "Damping the swing")
