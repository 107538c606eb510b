"""ament_python package ``mdslip_ros`` holding ``mdslip_core`` and ``mdslip_ros``."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "mdslip_ros"
MUJOCO = ["mujoco>=3.2", "imageio>=2.30", "imageio-ffmpeg>=0.4.9"]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["mdslip_core", "mdslip_core.*", "mdslip_ros", "mdslip_ros.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
    ],
    python_requires=">=3.10",
    # Hard requirements stay numpy/scipy: rclpy comes from the system ROS
    # install (package.xml) or from the optional ``ros`` extra below.
    install_requires=["numpy>=1.24", "scipy>=1.10", "numba>=0.60"],
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces", "rosbags>=0.10",
                "ruamel.yaml>=0.17"],  # params-file checks (also a rosbags dependency)
        "plot": ["matplotlib>=3.7", "tqdm>=4.60"],
        "dask": ["dask[distributed]>=2023.1"],
        # the MuJoCo plant (mujoco_driver) and its video: imageio + imageio-ffmpeg write MP4
        # (H.264 through a bundled ffmpeg binary) and GIF from the same frames
        "mujoco": MUJOCO,
        "test": ["pytest>=7", "hypothesis>=6", "ruff>=0.4", "matplotlib>=3.7", "tqdm>=4.60",
                 "pyyaml", "dask[distributed]>=2023.1", "colcon-core", "colcon-ros",
                 "colcon-python-setup-py", "mcap", *MUJOCO],  # mcap: an independent bag reader
    },
    zip_safe=True,
    maintainer="mdslip maintainers",
    maintainer_email="maintainers@mdslip.dev",
    description="MD-SLIP hopper analysis library and ROS 2 Jazzy controller stack",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "mdslip = mdslip_core.cli:main",
            "simulator = mdslip_ros.simulator_node:main",
            "stance_controller = mdslip_ros.stance_controller_node:main",
            "command_guard = mdslip_ros.command_guard_node:main",
            "apex_planner = mdslip_ros.apex_planner_node:main",
            "terrain = mdslip_ros.terrain_node:main",
            "recorder = mdslip_ros.recorder_node:main",
            "stack = mdslip_ros.stack:main",
            "mujoco_driver = mdslip_ros.mujoco_driver_node:main",
            "mujoco_robot = mdslip_ros.mujoco_driver_node:robot_main",
        ],
    },
)
