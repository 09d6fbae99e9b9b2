# Curriculum level 3 (paper Table 3) with the parameters of the run behind the published results.
description: "Level 3, paper-data preset: 4 obstacles, target up to 15 m/s, 920 m initial range"
preset: paper-data
level: 3
seed: 0
capture_steps: 10
