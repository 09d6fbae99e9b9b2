"""Analysis of runs: success@k and intervals, sim-to-sim validation, its report, the paper check,
robustness sweeps, the turn sweep and open-loop replay."""
