"""ROS 1 from Debian's archive as a live check (the paper's Fig. 6): the round trip of a URDF and a bag
through robot_state_publisher (:mod:`.roundtrip`, compared with our FK in :mod:`.tf_check`) and RViz
screenshots (:mod:`.rviz`), all in private sessions (:mod:`.processes`). ROS itself is optional: every
entry point says what is missing (:func:`.processes.ros_missing`) instead of failing on an import."""
