# Command from agent i to the simulated UAV i's low-level controller.
# The low-level controller turns the desired force into thrust and attitude (tilt-limited).

std_msgs/Header header                     # stamp: sim time of the state answered; frame_id "ned"
uint32 uav_id                              # 1..N
uint64 step                                # index of the SystemState step this command answers
geometry_msgs/Vector3 force                # desired total control force [N, ned] (tau in the paper)
float64 yaw_rate                           # desired yaw rate r [rad/s]
uint64 gamma_step                          # tag (step) of the newest gamma this agent has broadcast on /uav<i>/gamma; its neighbours wait for that one
