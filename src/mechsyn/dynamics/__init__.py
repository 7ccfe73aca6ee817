"""Dynamics of the spring 3-RPR platform: equations of motion, simulation, control."""
