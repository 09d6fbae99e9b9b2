# Fixed geometry: the three UAVs start west of two obstacles that leave a 120 m gap, with the
# stationary target beyond it. Tests obstacle avoidance through a gap narrower than 3 R_min.
description: "Fixed geometry: approach through a 120 m gap between two obstacles"
preset: paper-data
level: 1
seed: 0
capture_steps: 10
target:
  behaviour: stationary
initial_state:
  uav_0: {x: 120.0, y: 440.0, heading_deg: 0.0, speed: 20.0}
  uav_1: {x: 100.0, y: 500.0, heading_deg: 0.0, speed: 20.0}
  uav_2: {x: 120.0, y: 560.0, heading_deg: 0.0, speed: 20.0}
  target: {x: 760.0, y: 500.0, heading_deg: 0.0, speed: 0.0}
obstacles:
  - {x: 450.0, y: 370.0, radius: 70.0}
  - {x: 450.0, y: 630.0, radius: 70.0}
