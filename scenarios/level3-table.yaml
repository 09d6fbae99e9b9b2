# Curriculum level 3 with Table 1 as printed (a_y_max 2.5 m/s^2: R_min 160 m > r_cap, so the UAVs
# cannot circle inside the capture radius; this twin shows that).
description: "Level 3, paper-table preset: 4 obstacles, target up to 15 m/s, 920 m initial range"
preset: paper-table
level: 3
seed: 0
capture_steps: 10
