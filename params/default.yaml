# default: what `make book` runs. Scientifically meaningful at reduced size (about an hour on 2 cores).
profile: default
platforms:
  robots: [franka, kuka, laikago]
  steps: 2400           # 10 s at 240 Hz
  references: 5
