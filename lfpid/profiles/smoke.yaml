# smoke: the whole book on 2 cores in a few minutes (CI). Checks the pipeline, not the science.
profile: smoke
platforms:
  robots: [franka, kuka, laikago]
  steps: 480            # control periods per tracking run (2 s at 240 Hz)
  references: 1         # random reference trajectories per robot and controller
synthesis:
  robots: [franka, kuka, laikago]
  count: 2              # variants per base robot (plus the base robot itself)
labelling:
  budget: {population: 6, generations: 2, polish_evals: 8, steps: 480}
  workers: 2
  checks: 1             # variants per robot compared against Z-N / PID and perturbed
  perturbations: 4      # random full-theta perturbations per checked variant
filtering_stats:
  threshold_deg: 30.0   # controllability threshold (Sec 3.3.1)
  min_per_robot: 1      # the paper's minimum-per-robot rule (30 of 100), scaled to the count
meta_training:
  epochs: 60            # App A.1: up to 500 with early stopping after 50
  patience: 20
  steps: 480            # control periods per evaluation run
  references: 1         # test references per platform and controller
ppo_adaptation:
  robots: [franka, laikago]
  total_steps: 2048     # PPO environment steps per run (paper: 1M); 8 envs x n_steps per update
  n_steps: 128          # steps per environment per update (paper: 2048)
  episode_steps: 240    # control periods per episode (paper: 2000)
  validation_episodes: 1
  test_episodes: 2
  ablation_seeds: [42, 101]
  ablation_steps: 1024
  scratch_steps: 2048
  spot_steps: 4096      # the spot-check path at twice the main budget (paper: the main runs are at 1M)
  workers: 2
robustness:
  robots: [franka, laikago]
  seeds: 3              # evaluation seeds (paper: 100)
  episodes: 1           # episodes per seed and scenario (paper: 20)
  steps: 240            # control periods per episode (paper: 10,000)
  ceiling_variants: 1   # variants per platform in the optimisation-ceiling analysis
  ceiling_seeds: 1
  workers: 2
released:
  robots: [franka, laikago]
  members: 6            # DE population over the shared (Kp, Kd) (paper: 8)
  generations: 2        # (paper: 15)
  polish_evals: 6       # L-BFGS-B objective evaluations at most
  objective_steps: 720  # the released labelling objective's episode
  steps: 2000           # the released evaluation episode
beyond:
  robots: 3             # test-zoo robots (chapter 11)
  references: 2         # fresh references per robot and controller
  steps: 480
  wide_variants: 1      # platform variants with friction and damping 0-2 (training)
  train_robots: 2       # training-zoo robots (zoo seeds 2000+), apart from the test zoo
  validation_robots: 2  # validation-zoo robots (zoo seeds 3000+): the shipped model is chosen on them
  curve_robots: 1       # test robots whose search curves chapter 11 draws, from four starts
  workers: 2
