# Fixed geometry: the UAVs start 250 m from a target at the centre, 120 degrees apart, flying
# tangentially. No obstacles; checks the orbit entry alone.
description: "Fixed geometry: UAVs start on a 250 m ring around a stationary target"
preset: paper-data
level: 0
seed: 0
capture_steps: 10
target:
  behaviour: stationary
initial_state:
  uav_0: {x: 750.0, y: 500.0, heading_deg: 90.0, speed: 20.0}
  uav_1: {x: 375.0, y: 716.5, heading_deg: 210.0, speed: 20.0}
  uav_2: {x: 375.0, y: 283.5, heading_deg: 330.0, speed: 20.0}
  target: {x: 500.0, y: 500.0, heading_deg: 0.0, speed: 0.0}
obstacles: []
