"""Layer 1, the robot: the frozen model (:mod:`.model`), the robot file that builds it
(:mod:`.robot_file`, DH tables converted by :mod:`.dh`), the task file (:mod:`.task`) and where the
shipped ones live (:mod:`.shipped`). Imports only :mod:`cobot_casadi.spatial` of the package, and
no CasADi."""
from .errors import RobotFileError
from .model import JOINT_TYPES, Body, DHRow, Frame, Inertial, Joint, LinkFrame, Robot
from .robot_file import load_robot, parse_robot
from .shipped import ROBOTS_DIR, shipped_robots

__all__ = ["Body", "DHRow", "Frame", "Inertial", "JOINT_TYPES", "Joint", "LinkFrame", "Robot", "RobotFileError",
           "load_robot", "parse_robot", "ROBOTS_DIR", "shipped_robots"]
