"""Recorded robot data (CARMEN logs, ROS bags) turned into episodes like simulated ones."""

from .carmen import CarmenLog, carmen_episode, read_carmen, write_carmen
from .gridmap import GridAccumulator, map_from_scans

__all__ = ["CarmenLog", "carmen_episode", "read_carmen", "write_carmen", "GridAccumulator", "map_from_scans"]
