# Issue 32's fifth row: config/box.yaml's team and box from the ground and back, as config/pickup.yaml
# flies the paper's load (docs/pickup.md; docs/rigid_load.md, "From the ground and back"). Four UAVs
# on pads around a 2 kg box, 0.8 x 0.6 x 0.3 m, lying flat on the ground below the start of the
# circle, its wires at its top corners; TAKEOFF, PRETENSION, LIFT, TRANSPORT (the circle at 3 m/s),
# LOWER, RELEASE, LAND; the box set down flat at the circle's end and the UAVs landed beside it.
#   scripts/launch.sh --config config/pickup_box.yaml --record runs/pickup_box
name: pickup_box
uavs:
  count: 4
load:
  kind: rigid
  mass: 2.0                 # [kg]
  sides: [0.8, 0.6, 0.3]    # [m] along the body's x, y, z; inertia: the solid box's
  attach: top_corners
load_control:               # the swing damper on the attachment points (config/box.yaml's)
  law: tilt
duration: 117.0             # the nominal phases (config/pickup.yaml's): 114 s, and 3 s after DONE
profile:                    # config/pickup.yaml's: TRANSPORT leaves from rest
  - {gamma_start: 0.0,       gamma_end: 1.0,       v_start: 0.1, v_end: 0.5}
  - {gamma_start: 1.0,       gamma_end: 20.943951, v_start: 0.5, v_end: 3.0}
  - {gamma_start: 20.943951, gamma_end: 41.887902, v_start: 3.0, v_end: 3.0}
  - {gamma_start: 41.887902, gamma_end: 62.831853, v_start: 3.0, v_end: 0.0}
ground:
  height: 0.0               # [m] the plane z = 0 (ned): the circle flies 10 m above it
  friction: 0.5             # Coulomb coefficient: a wooden or cardboard box on grass or dry soil
graph: ring
initial:
  gamma: 0.0                # every agent starts at gamma = 0: the team lifts as one before the path
