"""Shared node toolkit: typed parameters, image conversion, QoS profiles, TF helpers."""
