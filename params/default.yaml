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
