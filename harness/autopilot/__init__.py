"""Acceleration-tracking autopilot: loop design from JSBSim's linearisation (``design``)."""
