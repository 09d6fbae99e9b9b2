name: level0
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
  wall_time_s: 185.0
  machine: Intel(R) Xeon(R) Processor, 2 cores, Linux, torch 2.13.0+cpu
  threads: 2
  episodes: 1034
  env_steps: 50048
  updates: 7760
  episodes_per_level:
  - level: 0
    episodes: 1034
    env_steps: 50048
    forced: false
  - level: 1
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
        rate: 0.93
        ci_low: 0.9125
        ci_high: 0.9442
        n: 1000.0
      success@5:
        rate: 0.922
        ci_low: 0.9037
        ci_high: 0.9371
        n: 1000.0
      success@10:
        rate: 0.863
        ci_low: 0.8403
        ci_high: 0.8829
        n: 1000.0
      paper:
        success@1: 0.986
        success@5: 0.97
        success@10: 0.951
      failure_causes:
        obstacle: 0
        wall: 0
        teammate: 123
        target: 14
        timeout: 0
        upset: 0
    level1:
      seed: 1000000
      success@1:
        rate: 0.809
        ci_low: 0.7835
        ci_high: 0.8322
        n: 1000.0
      success@5:
        rate: 0.781
        ci_low: 0.7543
        ci_high: 0.8055
        n: 1000.0
      success@10:
        rate: 0.694
        ci_low: 0.6647
        ci_high: 0.7218
        n: 1000.0
      paper:
        success@1: 0.86
        success@5: 0.839
        success@10: 0.794
      failure_causes:
        obstacle: 111
        wall: 4
        teammate: 156
        target: 24
        timeout: 11
        upset: 0
    level2:
      seed: 2000000
      success@1:
        rate: 0.757
        ci_low: 0.7295
        ci_high: 0.7826
        n: 1000.0
      success@5:
        rate: 0.712
        ci_low: 0.6832
        ci_high: 0.7392
        n: 1000.0
      success@10:
        rate: 0.64
        ci_low: 0.6098
        ci_high: 0.6692
        n: 1000.0
      paper:
        success@1: 0.84
        success@5: 0.821
        success@10: 0.752
      failure_causes:
        obstacle: 130
        wall: 11
        teammate: 184
        target: 24
        timeout: 11
        upset: 0
    level3:
      seed: 3000000
      success@1:
        rate: 0.621
        ci_low: 0.5905
        ci_high: 0.6506
        n: 1000.0
      success@5:
        rate: 0.596
        ci_low: 0.5653
        ci_high: 0.626
        n: 1000.0
      success@10:
        rate: 0.537
        ci_low: 0.506
        ci_high: 0.5677
        n: 1000.0
      paper:
        success@1: 0.805
        success@5: 0.754
        success@10: 0.692
      failure_causes:
        obstacle: 134
        wall: 84
        teammate: 178
        target: 50
        timeout: 17
        upset: 0
