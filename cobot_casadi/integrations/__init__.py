"""Layer 8, integrations: the generated code and its runs seen from other tools: the C harness
(:mod:`.c_harness`, checkout only), URDF export (:mod:`.urdf_export`), ROS 1 bags (:mod:`.ros_bags`)
and the live ROS 1 round trip and RViz pictures (:mod:`.ros1`)."""
