# Curriculum level 0 (paper Table 3) with the parameters of the run behind the published results.
description: "Level 0, paper-data preset: no obstacles, stationary target"
preset: paper-data
level: 0
seed: 0
capture_steps: 10
