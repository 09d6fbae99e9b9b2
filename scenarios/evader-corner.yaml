# Fixed geometry at level 3: the scripted evader starts near a corner, the UAVs far across the
# arena, with four obstacles in between.
description: "Fixed geometry, level 3: scripted evader near a corner behind four obstacles"
preset: paper-data
level: 3
seed: 0
capture_steps: 10
target:
  behaviour: evader
initial_state:
  uav_0: {x: 100.0, y: 150.0, heading_deg: 45.0, speed: 20.0}
  uav_1: {x: 150.0, y: 100.0, heading_deg: 45.0, speed: 20.0}
  uav_2: {x: 60.0, y: 300.0, heading_deg: 20.0, speed: 20.0}
  target: {x: 820.0, y: 820.0, heading_deg: 0.0, speed: 0.0}
obstacles:
  - {x: 400.0, y: 420.0, radius: 60.0}
  - {x: 620.0, y: 380.0, radius: 50.0}
  - {x: 380.0, y: 680.0, radius: 75.0}
  - {x: 650.0, y: 640.0, radius: 45.0}
