"""Simulated and recorded robot runs as episodes: sensors, odometry noise, the episode file.

    from topoeval.sim import simulate, open_episode
    path = simulate("office-1", out="office-1.episode", noise="paper", seed=0)
    ep = open_episode(path)
    for frame in ep.frames(): ...

Ray casting needs the `sim` extra (trimesh, embreex); reading episodes needs only NumPy.
"""

from .episode import Episode, EpisodeWriter, Frame, open_episode
from .odometry import NOISE, NoiseModel, get_noise_model, integrate_odometry, list_noise_models
from .sensors import SENSORS, Reading, Sensor, SensorRig, get_sensor, list_sensors
from .simulate import simulate

__all__ = [
    "Episode", "EpisodeWriter", "Frame", "open_episode", "NOISE", "NoiseModel", "get_noise_model",
    "integrate_odometry", "list_noise_models", "SENSORS", "Reading", "Sensor", "SensorRig", "get_sensor",
    "list_sensors", "simulate",
]
