"""One JSBSim airframe: loading, trim, envelope and linearisation (model), the autopilot designed
from it (design, flight_tests, design_report) and the reduced-order model fitted to it (calibrate)."""
