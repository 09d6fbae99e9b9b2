# Curriculum level 1 with Table 1 as printed (a_y_max 2.5 m/s^2: R_min 160 m > r_cap, so the UAVs
# cannot circle inside the capture radius; this twin shows that).
description: "Level 1, paper-table preset: no obstacles (Table 3 as printed), stationary target"
preset: paper-table
level: 1
seed: 0
capture_steps: 10
