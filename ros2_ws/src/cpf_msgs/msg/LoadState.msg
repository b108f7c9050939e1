# State of the point-mass payload.
geometry_msgs/Point position               # [m, ned]
geometry_msgs/Vector3 velocity             # [m/s, ned]
geometry_msgs/Vector3 acceleration         # [m/s^2, ned], from the last physics step
geometry_msgs/Vector3 external_force       # disturbance force acting on the load at this step [N, ned]

# Ground contact (scenario ground:; cpf_sim.dynamics, "Ground"): all false/0 without a ground
bool on_ground                             # resting on the ground: in the contact constraint set
bool sliding                               # on the ground and sliding (kinetic Coulomb friction); false while it sticks
float64 normal_force                       # [N] the ground's normal force on the load, >= 0; 0 off the ground
geometry_msgs/Vector3 friction_force       # [N, ned] the ground's tangential (friction) force on the load
uint32 contact_events                      # touchdowns and lift-offs of the load so far [count]
