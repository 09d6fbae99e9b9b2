# Curriculum level 1 (paper Table 3) with the parameters of the run behind the published results.
description: "Level 1, paper-data preset: 4 obstacles, stationary target"
preset: paper-data
level: 1
seed: 0
capture_steps: 10
