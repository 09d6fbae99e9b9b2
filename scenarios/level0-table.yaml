# Curriculum level 0 with Table 1 as printed (a_y_max 2.5 m/s^2: R_min 160 m > r_cap, so the UAVs
# cannot circle inside the capture radius; this twin shows that).
description: "Level 0, paper-table preset: no obstacles, stationary target"
preset: paper-table
level: 0
seed: 0
capture_steps: 10
