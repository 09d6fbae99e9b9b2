name: maddpg-cl
format: harness-policy/1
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
  wall_time_s: 2119.8
  machine: x86_64, 2 cores, Linux (vm)
  threads: 2
  episodes: 22000
  env_steps: 1413248
  updates: 178160
  episodes_per_level:
  - level: 0
    episodes: 1027
    env_steps: 50048
    forced: false
  - level: 1
    episodes: 6000
    env_steps: 312448
    forced: true
  - level: 2
    episodes: 6002
    env_steps: 404992
    forced: true
  - level: 3
    episodes: 8971
    env_steps: 645760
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
    imitation_epochs: 8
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
        rate: 0.935
        ci_low: 0.918
        ci_high: 0.9487
        n: 1000.0
      success@5:
        rate: 0.922
        ci_low: 0.9037
        ci_high: 0.9371
        n: 1000.0
      success@10:
        rate: 0.88
        ci_low: 0.8584
        ci_high: 0.8987
        n: 1000.0
      paper:
        success@1: 0.986
        success@5: 0.97
        success@10: 0.951
      failure_causes:
        obstacle: 0
        wall: 0
        teammate: 105
        target: 15
        timeout: 0
        upset: 0
    level1:
      seed: 1000000
      success@1:
        rate: 0.819
        ci_low: 0.7939
        ci_high: 0.8416
        n: 1000.0
      success@5:
        rate: 0.792
        ci_low: 0.7657
        ci_high: 0.816
        n: 1000.0
      success@10:
        rate: 0.7
        ci_low: 0.6709
        ci_high: 0.7276
        n: 1000.0
      paper:
        success@1: 0.86
        success@5: 0.839
        success@10: 0.794
      failure_causes:
        obstacle: 90
        wall: 1
        teammate: 143
        target: 39
        timeout: 27
        upset: 0
    level2:
      seed: 2000000
      success@1:
        rate: 0.7
        ci_low: 0.6709
        ci_high: 0.7276
        n: 1000.0
      success@5:
        rate: 0.65
        ci_low: 0.6199
        ci_high: 0.6789
        n: 1000.0
      success@10:
        rate: 0.598
        ci_low: 0.5673
        ci_high: 0.628
        n: 1000.0
      paper:
        success@1: 0.84
        success@5: 0.821
        success@10: 0.752
      failure_causes:
        obstacle: 105
        wall: 15
        teammate: 185
        target: 83
        timeout: 14
        upset: 0
    level3:
      seed: 3000000
      success@1:
        rate: 0.513
        ci_low: 0.482
        ci_high: 0.5439
        n: 1000.0
      success@5:
        rate: 0.462
        ci_low: 0.4313
        ci_high: 0.493
        n: 1000.0
      success@10:
        rate: 0.407
        ci_low: 0.377
        ci_high: 0.4377
        n: 1000.0
      paper:
        success@1: 0.805
        success@5: 0.754
        success@10: 0.692
      failure_causes:
        obstacle: 119
        wall: 74
        teammate: 186
        target: 184
        timeout: 30
        upset: 0
