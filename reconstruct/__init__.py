"""Reconstruct: measured sensor values to attitude (three-setpoint resolution, Wahba, filters)."""
