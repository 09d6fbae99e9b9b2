# Curriculum level 2 (paper Table 3) with the parameters of the run behind the published results.
description: "Level 2, paper-data preset: 4 obstacles, target up to 10 m/s"
preset: paper-data
level: 2
seed: 0
capture_steps: 10
