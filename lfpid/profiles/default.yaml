# default: what `make book` runs. Scientifically meaningful at reduced size (about an hour on 2 cores).
profile: default
platforms:
  robots: [franka, kuka, laikago]
  steps: 2400           # 10 s at 240 Hz
  references: 5
synthesis:
  robots: [franka, kuka, laikago]
  count: 20
labelling:
  budget: {population: 12, generations: 15, polish_evals: 40, steps: 2000}
  workers: 2
  checks: 3
  perturbations: 20
filtering_stats:
  threshold_deg: 30.0
  min_per_robot: 6
meta_training:
  epochs: 500
  patience: 50
  steps: 2400
  references: 3
ppo_adaptation:
  robots: [franka, laikago]
  total_steps: 163840   # 10 PPO updates of 8 x 2048 steps (paper: 1M)
  n_steps: 2048
  episode_steps: 2000
  validation_episodes: 2
  test_episodes: 5
  ablation_seeds: [42, 101, 202, 303, 404]
  ablation_steps: 65536
  scratch_steps: 163840
  spot_steps: 1000000   # one run per platform at the paper's 1M steps (about 13 min each at 1300 steps/s)
  workers: 2
robustness:
  robots: [franka, laikago]
  seeds: 20
  episodes: 2
  steps: 2400
  ceiling_variants: 4
  ceiling_seeds: 2
  workers: 2
released:
  robots: [franka, laikago]
  members: 16
  generations: 20
  polish_evals: 40
  objective_steps: 720
  steps: 2000
beyond:
  robots: 30            # test-zoo robots (chapter 11), on top of the three platforms
  references: 8
  steps: 2400
  wide_variants: 10     # platform variants with friction and damping 0-2 (training)
  train_robots: 20      # training-zoo robots (zoo seeds 2000+), apart from the test zoo
  validation_robots: 12  # validation-zoo robots (zoo seeds 3000+): the shipped model is chosen on them
  curve_robots: 12       # test robots whose search curves chapter 11 draws, from four starts
  workers: 2
