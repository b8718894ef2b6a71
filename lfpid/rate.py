"""The control loop's clock, in a module that imports nothing: every closed loop of lfpid runs
at PyBullet's default step, and what only needs the period (the controller, params files, the
CLI's parser) need not load PyBullet to know it."""

#: Control rate of every closed loop in this project (Hz): PyBullet's default step.
RATE_HZ = 240.0
#: Control period (s).
DT = 1.0 / RATE_HZ
