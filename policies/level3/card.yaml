name: level3
format: harness-policy/1
preset: paper-data
preset_params:
  ay_max: 10.0
  ax_max: 2.4
  laser_range: 200.0
  laser_count: 16
observation:
  uav:
  - - own_position
    - 2
  - - own_velocity
    - 2
  - - teammate_positions
    - 4
  - - goal_distance_bearing
    - 2
  - - lasers
    - 16
  target:
  - - own_position
    - 2
  - - own_velocity
    - 2
  - - lasers
    - 16
  - - uav_distances
    - 3
action:
  size: 2
  uav: (a_x / a_x_max, a_y / a_y_max) in the trajectory frame
  target: world-frame acceleration / a_tar_max
actors:
  uav_0: pursuer
  uav_1: pursuer
  uav_2: pursuer
  target: target
networks:
  pursuer:
    layers:
    - 26
    - 128
    - 128
    - 2
    hidden_activation: relu
    output_activation: tanh
  target:
    layers:
    - 23
    - 128
    - 128
    - 2
    hidden_activation: relu
    output_activation: tanh
training:
  command: harness train --out runs/maddpg-cl --seed 0 --minutes 95 --export policies
  seed: 0
  wall_time_s: 3604.5
  machine: Intel(R) Xeon(R) Processor, 2 cores, Linux, torch 2.13.0+cpu
  threads: 2
  episodes: 32000
  env_steps: 2649216
  updates: 332656
  episodes_per_level:
  - level: 0
    episodes: 1034
    env_steps: 50048
    forced: false
  - level: 1
    episodes: 6002
    env_steps: 320512
    forced: true
  - level: 2
    episodes: 6000
    env_steps: 408768
    forced: true
  - level: 3
    episodes: 18964
    env_steps: 1869888
    current: true
  config:
    preset: paper-data
    capture_steps: 10
    seed: 0
    n_envs: 64
    updates_per_env_step: 0.125
    warmup_env_steps: 20000
    max_env_steps: 50000000
    max_minutes: 95.0
    noise_decay_env_steps: 4000000
    imitation_episodes: 1000
    imitation_epochs: 16
    imitation_rounds: 3
    critic_warmup_updates: 4000
    eval_every_episodes: 2000
    eval_episodes: 200
    checkpoint_minutes: 5.0
    final_eval_episodes: 1000
    threads: 2
    maddpg:
      hidden:
      - 128
      - 128
      batch_size: 256
      buffer_size: 1000000
      gamma: 0.99
      tau: 0.01
      actor_lr: 0.0001
      critic_lr: 0.0004
      noise_start: 0.2
      noise_end: 0.01
      shared_pursuer_actor: true
      reward_scale: 0.1
      grad_clip: 1.0
      anchor_weight: 0.5
      target_anchor_weight: 0.0
    curriculum:
      levels:
      - 0
      - 1
      - 2
      - 3
      window: 300
      threshold: 0.8
      min_episodes: 1000
      min_steps: 50000
      max_episodes: 6000
evaluation:
  episodes_per_level: 1000
  seed: 0
  backend: pointmass
  levels:
    level0:
      seed: 0
      success@1:
        rate: 0.941
        ci_low: 0.9246
        ci_high: 0.954
        n: 1000.0
      success@5:
        rate: 0.928
        ci_low: 0.9103
        ci_high: 0.9424
        n: 1000.0
      success@10:
        rate: 0.869
        ci_low: 0.8467
        ci_high: 0.8885
        n: 1000.0
      paper:
        success@1: 0.986
        success@5: 0.97
        success@10: 0.951
      failure_causes:
        obstacle: 0
        wall: 0
        teammate: 117
        target: 14
        timeout: 0
        upset: 0
    level1:
      seed: 1000000
      success@1:
        rate: 0.842
        ci_low: 0.8181
        ci_high: 0.8633
        n: 1000.0
      success@5:
        rate: 0.82
        ci_low: 0.795
        ci_high: 0.8426
        n: 1000.0
      success@10:
        rate: 0.721
        ci_low: 0.6924
        ci_high: 0.7479
        n: 1000.0
      paper:
        success@1: 0.86
        success@5: 0.839
        success@10: 0.794
      failure_causes:
        obstacle: 75
        wall: 0
        teammate: 160
        target: 29
        timeout: 15
        upset: 0
    level2:
      seed: 2000000
      success@1:
        rate: 0.775
        ci_low: 0.7481
        ci_high: 0.7998
        n: 1000.0
      success@5:
        rate: 0.726
        ci_low: 0.6975
        ci_high: 0.7527
        n: 1000.0
      success@10:
        rate: 0.645
        ci_low: 0.6148
        ci_high: 0.6741
        n: 1000.0
      paper:
        success@1: 0.84
        success@5: 0.821
        success@10: 0.752
      failure_causes:
        obstacle: 78
        wall: 4
        teammate: 204
        target: 26
        timeout: 43
        upset: 0
    level3:
      seed: 3000000
      success@1:
        rate: 0.481
        ci_low: 0.4502
        ci_high: 0.512
        n: 1000.0
      success@5:
        rate: 0.384
        ci_low: 0.3544
        ci_high: 0.4145
        n: 1000.0
      success@10:
        rate: 0.264
        ci_low: 0.2376
        ci_high: 0.2922
        n: 1000.0
      paper:
        success@1: 0.805
        success@5: 0.754
        success@10: 0.692
      failure_causes:
        obstacle: 130
        wall: 34
        teammate: 326
        target: 36
        timeout: 210
        upset: 0
