# smoke: the whole book on 2 cores in a few minutes (CI). Checks the pipeline, not the science.
profile: smoke
platforms:
  robots: [franka, kuka, laikago]
  steps: 480            # control periods per tracking run (2 s at 240 Hz)
  references: 1         # random reference trajectories per robot and controller
