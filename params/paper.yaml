# paper: the paper's sizes (Sec 4.4, App A), for a many-core machine or a Dask cluster.
profile: paper
platforms:
  robots: [franka, kuka, laikago]
  steps: 10000          # the paper's 10,000-step evaluation episodes
  references: 10        # "10 randomized trajectories" (Sec 4.5)
