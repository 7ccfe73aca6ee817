"""Statics of the spring 3-RPR platform: potential energy and its equilibria."""
