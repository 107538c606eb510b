"""Benchmarks and campaigns: run from the repository root as modules that share code,
``./dev python -m benchmarks.<name>`` (the ROS ones import the helpers of ``test.ros``)."""
