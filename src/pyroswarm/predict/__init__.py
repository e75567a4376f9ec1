"""Predict: input-convex spread networks (PyTorch), training, metrics, export to a numpy surrogate."""
