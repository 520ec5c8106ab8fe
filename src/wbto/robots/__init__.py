"""Robot models: config -> reduced Pinocchio model with feet, soles and nominal posture."""
from .loader import Foot, Robot, RobotUnavailable, is_available, load_robot, robot_root

__all__ = ["Foot", "Robot", "RobotUnavailable", "is_available", "load_robot", "robot_root"]
