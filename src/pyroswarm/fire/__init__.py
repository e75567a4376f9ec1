"""Fire: landscapes, weather, FBP rates and the Cell2Fire-style spread engine (numpy; no torch, no solver)."""

from pyroswarm.fire.engine import (
    BURNED,
    BURNING,
    NONFUEL,
    QUENCHED,
    UNBURNED,
    EngineSettings,
    FireSimulator,
    FireState,
)
from pyroswarm.fire.generate import generate_patchy, homogeneous
from pyroswarm.fire.landscape import Landscape, load_instance
from pyroswarm.fire.weather import Weather, constant_weather, read_weather

__all__ = [
    "BURNED",
    "BURNING",
    "NONFUEL",
    "QUENCHED",
    "UNBURNED",
    "EngineSettings",
    "FireSimulator",
    "FireState",
    "Landscape",
    "Weather",
    "constant_weather",
    "generate_patchy",
    "homogeneous",
    "load_instance",
    "read_weather",
]
