name: maddpg-cl-transfer-level1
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
  - - last_command
    - 2
  - - achieved_acceleration
    - 2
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
    - 38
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
  command: harness train --out runs/maddpg-cl-transfer-s1 --seed 1 --minutes 100 --max-env-steps 700000
    --actor-hidden 256,256 --target-actor-hidden 128,128 --actor-features teammates-heading-frame --teacher
    orbit_exponent=5 --teacher orbit_steep_from=70 --target-contact-cost 20 --eval-every 500 --last-level-eval-every
    100 --eval-episodes 1000 --max-level-episodes 1500 --backend reduced --randomise default --observation
    paper+actuator
  resumes: []
  seed: 1
  wall_time_s: 1155.7
  machine: AMD EPYC, 2 cores, Linux, torch 2.13.0+cpu
  threads: 2
  episodes: 2101
  env_steps: 79360
  updates: 11424
  episodes_per_level:
  - level: 0
    episodes: 601
    env_steps: 21376
    forced: false
  - level: 1
    episodes: 1500
    env_steps: 57984
    forced: true
  - level: 2
    episodes: 0
    env_steps: 0
    current: true
  config:
    preset: paper-data
    capture_steps: 10
    seed: 1
    n_envs: 64
    updates_per_env_step: 0.125
    warmup_env_steps: 20000
    max_env_steps: 700000
    max_minutes: 100.0
    noise_decay_env_steps: 4000000
    imitation_episodes: 1000
    imitation_epochs: 16
    imitation_rounds: 3
    critic_warmup_updates: 4000
    target_imitation: true
    target_contact_cost: 20.0
    reward_forms: paper
    target_kinematics: paper
    backend: reduced
    aircraft: aerosonde-uav
    randomisation:
      ay_omega_scale:
      - 0.75
      - 1.25
      ay_zeta_scale:
      - 0.7
      - 1.5
      ay_delay_add_s:
      - 0.0
      - 0.2
      speed_omega_scale:
      - 0.6
      - 1.4
      speed_zeta_scale:
      - 0.6
      - 1.4
    observation: paper+actuator
    eval_backend: null
    target_frozen_after_episodes: null
    eval_every_episodes: 500
    last_level_eval_every_episodes: 100
    eval_episodes: 1000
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
      max_episodes: 1500
      rule: paper
      buffer_size: 1000000
      run_steps_min: 0
evaluation:
  episodes_per_level: 1000
  seed: 0
  backend: reduced
  target_kinematics: paper
  levels:
    level0:
      seed: 0
      success@1:
        rate: 0.958
        ci_low: 0.9437
        ci_high: 0.9688
        n: 1000.0
      success@5:
        rate: 0.944
        ci_low: 0.928
        ci_high: 0.9566
        n: 1000.0
      success@10:
        rate: 0.921
        ci_low: 0.9026
        ci_high: 0.9362
        n: 1000.0
      paper:
        success@1: 0.986
        success@5: 0.97
        success@10: 0.951
      failure_causes:
        obstacle: 0
        wall: 0
        teammate: 61
        target: 18
        timeout: 0
        upset: 0
    level1:
      seed: 1000000
      success@1:
        rate: 0.777
        ci_low: 0.7502
        ci_high: 0.8017
        n: 1000.0
      success@5:
        rate: 0.753
        ci_low: 0.7253
        ci_high: 0.7787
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
        obstacle: 193
        wall: 3
        teammate: 61
        target: 22
        timeout: 0
        upset: 0
    level2:
      seed: 2000000
      success@1:
        rate: 0.665
        ci_low: 0.6352
        ci_high: 0.6936
        n: 1000.0
      success@5:
        rate: 0.624
        ci_low: 0.5936
        ci_high: 0.6535
        n: 1000.0
      success@10:
        rate: 0.583
        ci_low: 0.5522
        ci_high: 0.6132
        n: 1000.0
      paper:
        success@1: 0.84
        success@5: 0.821
        success@10: 0.752
      failure_causes:
        obstacle: 247
        wall: 32
        teammate: 99
        target: 39
        timeout: 0
        upset: 0
    level3:
      seed: 3000000
      success@1:
        rate: 0.47
        ci_low: 0.4392
        ci_high: 0.501
        n: 1000.0
      success@5:
        rate: 0.421
        ci_low: 0.3908
        ci_high: 0.4518
        n: 1000.0
      success@10:
        rate: 0.376
        ci_low: 0.3465
        ci_high: 0.4064
        n: 1000.0
      paper:
        success@1: 0.805
        success@5: 0.754
        success@10: 0.692
      failure_causes:
        obstacle: 275
        wall: 187
        teammate: 105
        target: 56
        timeout: 1
        upset: 0
