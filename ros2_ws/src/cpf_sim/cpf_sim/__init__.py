"""Physics of N multirotors carrying a suspended point-mass load on wires (Udwadia-Kalaba), as a ROS 2 node."""
