"""ROS side of the core library: the only part of cpf_core that imports rclpy or cpf_msgs.

qos      the QoS profiles of every topic (docs/architecture.md, "QoS")
spin     the executor, the spin loop, run_node() for the entry points, exit_with_parent()
convert  cpf_msgs messages <-> core objects (Mission <-> MissionSpec, CommGraph <-> graph.CommGraph)
"""
