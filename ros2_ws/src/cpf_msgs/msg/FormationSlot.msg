# Where UAV i flies in the load frame {l} (paper Sec. VI, eq. 51), and its model for the controller.
uint32 uav_id                              # 1..N
float64 mu                                 # elevation rotation about the load-frame y axis [rad]
float64 l                                  # azimuth rotation about the load-frame z axis [rad]
float64 wire_length                        # L_i [m]
float64 mass                               # UAV mass [kg]
geometry_msgs/Vector3 drag                 # diagonal of the linear drag matrix D [N s/m, ned]
float64 gamma0                             # initial path parameter gamma_i(0) [m]
geometry_msgs/Point attach                 # where its wire is attached to a rigid load [m, load body frame FRD, from its centre of mass]; 0 for the point mass (docs/rigid_load.md)
