"""Layer 0, the robot: the frozen model (:mod:`.model`), the robot file that builds it
(:mod:`.robot_file`), the task file (:mod:`.task`) and where the shipped ones live
(:mod:`.shipped`). Imports nothing of the package above it, and no CasADi."""
from .errors import RobotFileError
from .model import Frame, Joint, Robot
from .robot_file import load_robot, parse_robot
from .shipped import ROBOTS_DIR, shipped_robots

__all__ = ["Frame", "Joint", "Robot", "RobotFileError", "load_robot", "parse_robot", "ROBOTS_DIR", "shipped_robots"]
