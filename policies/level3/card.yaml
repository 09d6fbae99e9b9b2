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
    - 34
    - 256
    - 256
    - 2
    hidden_activation: relu
    output_activation: tanh
    features:
      name: teammates-heading-frame
      arena:
      - 1000.0
      - 1000.0
      length_scale: 50.0
  target:
    layers:
    - 23
    - 128
    - 128
    - 2
    hidden_activation: relu
    output_activation: tanh
training:
  command: harness train --out runs/maddpg-cl-narrow-e500 --seed 0 --minutes 85 --actor-hidden 256,256
    --target-actor-hidden 128,128 --actor-features teammates-heading-frame --teacher orbit_exponent=5
    --teacher orbit_steep_from=70 --target-contact-cost 20 --eval-every 500 --eval-episodes 300
  resumes: []
  seed: 0
  wall_time_s: 3251.7
  machine: Intel(R) Xeon(R) Processor @ 2.00GHz, 2 cores, Linux, torch 2.13.0+cpu
  threads: 2
  episodes: 7001
  env_steps: 415616
  updates: 53456
  episodes_per_level:
  - level: 0
    episodes: 1188
    env_steps: 50048
    forced: false
  - level: 1
    episodes: 1000
    env_steps: 50368
    forced: false
  - level: 2
    episodes: 4393
    env_steps: 280704
    forced: false
  - level: 3
    episodes: 420
    env_steps: 34496
    current: true
  config:
    preset: paper-data
    capture_steps: 10
    seed: 0
    n_envs: 64
    updates_per_env_step: 0.125
    warmup_env_steps: 20000
    max_env_steps: 50000000
    max_minutes: 85.0
    noise_decay_env_steps: 4000000
    imitation_episodes: 1000
    imitation_epochs: 16
    imitation_rounds: 3
    critic_warmup_updates: 4000
    target_imitation: true
    target_contact_cost: 20.0
    target_frozen_after_episodes: null
    eval_every_episodes: 500
    eval_episodes: 300
    checkpoint_minutes: 5.0
    final_eval_episodes: 1000
    threads: 2
    teacher:
      orbit_radius: null
      avoid_range: 90.0
      avoid_gain: 2.5
      slow_range: 150.0
      wall_margin: 35.0
      max_shift: 25.0
      target_range: 30.0
      target_gain: 3.0
      cone_range: 100.0
      cone_miss: 25.0
      cone_gain: 4.0
      teammate_range: 45.0
      teammate_gain: 2.0
      turn_time: 0.5
      cruise_speed: 28.0
      approach_distance: 180.0
      chase_speed: null
      orbit_exponent: 5.0
      orbit_steep_from: 70.0
    maddpg:
      hidden:
      - 128
      - 128
      actor_hidden:
      - 256
      - 256
      target_actor_hidden:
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
      actor_features: teammates-heading-frame
      actor_feature_length: 50.0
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
        rate: 0.979
        ci_low: 0.9681
        ci_high: 0.9862
        n: 1000.0
      success@5:
        rate: 0.979
        ci_low: 0.9681
        ci_high: 0.9862
        n: 1000.0
      success@10:
        rate: 0.979
        ci_low: 0.9681
        ci_high: 0.9862
        n: 1000.0
      paper:
        success@1: 0.986
        success@5: 0.97
        success@10: 0.951
      failure_causes:
        obstacle: 0
        wall: 0
        teammate: 12
        target: 9
        timeout: 0
        upset: 0
    level1:
      seed: 1000000
      success@1:
        rate: 0.888
        ci_low: 0.8669
        ci_high: 0.9061
        n: 1000.0
      success@5:
        rate: 0.88
        ci_low: 0.8584
        ci_high: 0.8987
        n: 1000.0
      success@10:
        rate: 0.863
        ci_low: 0.8403
        ci_high: 0.8829
        n: 1000.0
      paper:
        success@1: 0.86
        success@5: 0.839
        success@10: 0.794
      failure_causes:
        obstacle: 86
        wall: 2
        teammate: 26
        target: 17
        timeout: 6
        upset: 0
    level2:
      seed: 2000000
      success@1:
        rate: 0.879
        ci_low: 0.8573
        ci_high: 0.8978
        n: 1000.0
      success@5:
        rate: 0.859
        ci_low: 0.8361
        ci_high: 0.8792
        n: 1000.0
      success@10:
        rate: 0.824
        ci_low: 0.7992
        ci_high: 0.8464
        n: 1000.0
      paper:
        success@1: 0.84
        success@5: 0.821
        success@10: 0.752
      failure_causes:
        obstacle: 92
        wall: 9
        teammate: 38
        target: 29
        timeout: 8
        upset: 0
    level3:
      seed: 3000000
      success@1:
        rate: 0.749
        ci_low: 0.7212
        ci_high: 0.7749
        n: 1000.0
      success@5:
        rate: 0.714
        ci_low: 0.6852
        ci_high: 0.7411
        n: 1000.0
      success@10:
        rate: 0.65
        ci_low: 0.6199
        ci_high: 0.6789
        n: 1000.0
      paper:
        success@1: 0.805
        success@5: 0.754
        success@10: 0.692
      failure_causes:
        obstacle: 139
        wall: 61
        teammate: 47
        target: 62
        timeout: 41
        upset: 0
