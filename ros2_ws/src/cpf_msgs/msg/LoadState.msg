# State of the payload: a point mass (the paper's) or a rigid body (load.kind: rigid; docs/rigid_load.md).
geometry_msgs/Point position               # [m, ned]
geometry_msgs/Vector3 velocity             # [m/s, ned]
geometry_msgs/Vector3 acceleration         # [m/s^2, ned], from the last physics step
geometry_msgs/Vector3 external_force       # push acting on the load over the step from this state (scenario disturbance:) [N, ned]; the air's force is drag_force

# Ground contact (scenario ground:; cpf_sim.dynamics, "Ground"): all false/0 without a ground
bool on_ground                             # resting on the ground: in the contact constraint set
bool sliding                               # on the ground and sliding (kinetic Coulomb friction); false while it sticks
float64 normal_force                       # [N] the ground's normal force on the load, >= 0; 0 off the ground
geometry_msgs/Vector3 friction_force       # [N, ned] the ground's tangential (friction) force on the load
uint32 contact_events                      # touchdowns and lift-offs of the load so far [count]

# The air (scenario wind:; docs/wind.md): 0 in calm air (no wind: section)
geometry_msgs/Vector3 wind                 # [m/s, ned] the air's velocity at the load
geometry_msgs/Vector3 drag_force           # [N, ned] the air's force on the load, 1/2 rho C_dA |wind - velocity| (wind - velocity), held over the step from this state

# A rigid-body load (load.kind: rigid; docs/rigid_load.md): identity and 0 for the point mass
geometry_msgs/Quaternion orientation       # attitude, body FRD -> ned (x y z w); position is its centre of mass
geometry_msgs/Vector3 angular_velocity     # body rates p, q, r [rad/s, body FRD]
