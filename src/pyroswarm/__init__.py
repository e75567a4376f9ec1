"""pyroswarm: plan drone swarms that put out wildfires (predict-then-optimize, Pan et al.)."""

__version__ = "0.1.0"
