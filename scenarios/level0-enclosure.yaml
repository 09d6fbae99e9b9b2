# Level 0 with the stricter capture rule: the target must also lie inside the UAVs' triangle.
# Off by default: in the paper's logged successes the target is not always inside the triangle.
description: "Level 0 with the enclosure requirement on every capture step"
preset: paper-data
level: 0
seed: 0
capture_steps: 10
require_enclosure: true
