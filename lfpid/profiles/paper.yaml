# paper: the paper's sizes (Sec 4.4, App A), for a many-core machine or a Dask cluster.
profile: paper
platforms:
  robots: [franka, kuka, laikago]
  steps: 10000          # the paper's 10,000-step evaluation episodes
  references: 10        # "10 randomized trajectories" (Sec 4.5)
synthesis:
  robots: [franka, kuka, laikago]
  count: 100            # Table A.3: 100 per robot + 3 base robots = 303
labelling:
  budget: {population: 8, generations: 15, polish_evals: 20, steps: 2000}   # Table A.3 / Alg. 2
  workers: 8
  checks: 10
  perturbations: 50
filtering_stats:
  threshold_deg: 30.0
  min_per_robot: 30
meta_training:
  epochs: 500
  patience: 50
  steps: 10000          # the paper's 10,000-step episodes
  references: 10
ppo_adaptation:
  robots: [franka, laikago]
  total_steps: 1000000  # Sec 3.2.2 / Table A.2
  n_steps: 2048
  episode_steps: 2000   # Table A.4
  validation_episodes: 5
  test_episodes: 20
  ablation_seeds: [42, 101, 202, 303, 404]   # Table D.1
  ablation_steps: 1000000
  scratch_steps: 1000000
  spot_steps: 0         # the main runs are at the paper's budget already
  workers: 8
robustness:
  robots: [franka, laikago]
  seeds: 100            # Sec 4.4.2: seeds 0-99
  episodes: 20
  steps: 10000
  ceiling_variants: 20
  ceiling_seeds: 5
  workers: 8
released:
  robots: [franka, laikago]
  members: 8            # Table A.3: DE population 8, 15 iterations
  generations: 15
  polish_evals: 100     # the released polish, run to convergence within 100 evaluations
  objective_steps: 720  # the released code's labelling objective
  steps: 2000           # Table A.4 episode
beyond:
  robots: 100
  references: 8
  steps: 2400
  wide_variants: 30     # platform variants with friction and damping 0-2 (training)
  train_robots: 100     # training-zoo robots (zoo seeds 2000+), apart from the test zoo
  validation_robots: 40  # validation-zoo robots (zoo seeds 3000+): the shipped model is chosen on them
  curve_robots: 100       # test robots whose search curves chapter 11 draws, from four starts
  workers: 2
