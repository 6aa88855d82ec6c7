"""Sensors: the MARMOTTES sensor catalogue, its targets, environment and frames."""
