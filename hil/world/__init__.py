"""The world around the firmware: SUR IV's rigid-body model in the pool (hil.world.robot) and
the pool itself, its disturbances and obstacles (hil.world.pool)."""

from .pool import ObstacleTrack, PoolEnv, clearance_to_solid
from .robot import (G, RobotModel, RobotParams, RobotState, cap_fraction, euler_from_quat,
                    quat_from_euler, quat_to_matrix, thruster_geometry)

__all__ = ["G", "RobotModel", "RobotParams", "RobotState", "PoolEnv", "ObstacleTrack",
           "clearance_to_solid", "cap_fraction", "euler_from_quat", "quat_from_euler",
           "quat_to_matrix", "thruster_geometry"]
