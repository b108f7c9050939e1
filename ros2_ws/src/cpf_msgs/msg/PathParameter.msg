# Path parameter of agent i, exchanged with its neighbours in the communication graph.

std_msgs/Header header                     # stamp: sim time at which gamma holds
uint32 uav_id                              # sender, 1..N
uint64 step                                # the state step index at which gamma holds
float64 gamma                              # path parameter [m] (arc length along the load path)
float64 gamma_dot                          # its rate [m/s]
