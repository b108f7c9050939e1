# State of the point-mass payload.
geometry_msgs/Point position               # [m, ned]
geometry_msgs/Vector3 velocity             # [m/s, ned]
geometry_msgs/Vector3 acceleration         # [m/s^2, ned], from the last physics step
geometry_msgs/Vector3 external_force       # disturbance force acting on the load at this step [N, ned]
