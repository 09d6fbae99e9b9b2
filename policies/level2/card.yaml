name: level2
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
  wall_time_s: 1095.7
  machine: Intel(R) Xeon(R) Processor, 2 cores, Linux, torch 2.13.0+cpu
  threads: 2
  episodes: 13036
  env_steps: 779328
  updates: 98920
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
    episodes: 0
    env_steps: 0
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
        rate: 0.945
        ci_low: 0.9291
        ci_high: 0.9575
        n: 1000.0
      success@5:
        rate: 0.928
        ci_low: 0.9103
        ci_high: 0.9424
        n: 1000.0
      success@10:
        rate: 0.888
        ci_low: 0.8669
        ci_high: 0.9061
        n: 1000.0
      paper:
        success@1: 0.986
        success@5: 0.97
        success@10: 0.951
      failure_causes:
        obstacle: 0
        wall: 0
        teammate: 100
        target: 12
        timeout: 0
        upset: 0
    level1:
      seed: 1000000
      success@1:
        rate: 0.824
        ci_low: 0.7992
        ci_high: 0.8464
        n: 1000.0
      success@5:
        rate: 0.795
        ci_low: 0.7689
        ci_high: 0.8189
        n: 1000.0
      success@10:
        rate: 0.707
        ci_low: 0.678
        ci_high: 0.7344
        n: 1000.0
      paper:
        success@1: 0.86
        success@5: 0.839
        success@10: 0.794
      failure_causes:
        obstacle: 103
        wall: 2
        teammate: 150
        target: 20
        timeout: 18
        upset: 0
    level2:
      seed: 2000000
      success@1:
        rate: 0.656
        ci_low: 0.626
        ci_high: 0.6848
        n: 1000.0
      success@5:
        rate: 0.601
        ci_low: 0.5703
        ci_high: 0.6309
        n: 1000.0
      success@10:
        rate: 0.507
        ci_low: 0.476
        ci_high: 0.5379
        n: 1000.0
      paper:
        success@1: 0.84
        success@5: 0.821
        success@10: 0.752
      failure_causes:
        obstacle: 115
        wall: 18
        teammate: 196
        target: 116
        timeout: 48
        upset: 0
    level3:
      seed: 3000000
      success@1:
        rate: 0.405
        ci_low: 0.375
        ci_high: 0.4357
        n: 1000.0
      success@5:
        rate: 0.332
        ci_low: 0.3035
        ci_high: 0.3618
        n: 1000.0
      success@10:
        rate: 0.249
        ci_low: 0.2232
        ci_high: 0.2767
        n: 1000.0
      paper:
        success@1: 0.805
        success@5: 0.754
        success@10: 0.692
      failure_causes:
        obstacle: 174
        wall: 123
        teammate: 253
        target: 103
        timeout: 98
        upset: 0
