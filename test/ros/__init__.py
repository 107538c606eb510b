"""ROS 2 tests; shared helpers: ros_procs, domains, hostile (import them package-relative)."""
