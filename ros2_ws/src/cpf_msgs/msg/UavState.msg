# State of one multirotor in a SystemState snapshot.
# World frame is NED ("ned"), body frame is FRD. Quaternion: body -> world.

uint32 id                                  # UAV id, 1..N

geometry_msgs/Pose pose                    # position [m, ned]; orientation body(FRD) -> ned
geometry_msgs/Vector3 velocity             # linear velocity [m/s, ned]
geometry_msgs/Vector3 angular_velocity     # body rates p, q, r [rad/s, FRD body]

geometry_msgs/Vector3 cable_force          # force of the wire on this UAV [N, ned] (tau_L,i)
float64 tension                            # wire tension [N], >= 0; 0 while slack
bool taut                                  # true while the wire is in the constraint set (pulling)
float64 constraint_residual                # violation of ||p_i - p_l|| <= L_i [m]: | ||p_i - p_l|| - L_i | taut, max(0, ||p_i - p_l|| - L_i) slack

float64 thrust                             # applied collective thrust [N], along body -z
geometry_msgs/Vector3 commanded_force      # desired force being applied [N, ned], after saturation
bool command_stale                         # true if the command for this step timed out (last one held)
bool command_saturated                     # true if the command was saturated (thrust or tilt limit)
geometry_msgs/Vector3 external_force       # disturbance force acting on this UAV at this step (wind, gust) [N, ned]; the controller does not see it
uint64 gamma_step                          # gamma_step of the newest accepted command (ForceCommand.gamma_step): the newest gamma of this UAV that exists
uint32 command_latency                     # state-to-command latency [steps]: a command answering this state acts from step + command_latency (scenario uavs.latency_steps)
uint32 command_age                         # [steps] from the state the command in force (the one that made this state) answered to the step it acted on: command_latency when on time, more while held or late
