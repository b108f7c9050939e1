"""The pure core of the system: scenario, paths, speed profile, formation, graph, geometry and
the CDR wire codec. No module of this package imports rclpy; the ROS-side helpers (QoS, executor
and spin, node entry, message conversions) are in the subpackage ``cpf_core.ros``."""
