"""Shared test set-up: plots render off-screen (Agg).  ROS tests set up their environment
in test/ros/conftest.py."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
