"""The control loop's clock, in a module that imports nothing heavy: what only needs the period
(the controller, params files, the CLI's parser) need not load PyBullet to know it.

The book's loops run at PyBullet's default step, one simulation step per control period
(`PAPER`). A user's loop may run faster (`lfpid tune --rate`), and the simulation may take
several physics steps per control period (`Rate.substeps`), the torque held between them, as a
zero-order hold does: PyBullet applies joint damping explicitly, which a finer physics step makes
stable and accurate (`linearised.PlantDamping`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: Control rate of the paper's loops (Hz): PyBullet's default step.
RATE_HZ = 240.0
#: Control period of the paper's loops (s).
DT = 1.0 / RATE_HZ
#: The fastest control rate lfpid simulates (Hz), and the most physics steps per period: beyond
#: them a tuning run costs minutes per second simulated.
MAX_RATE_HZ, MAX_SUBSTEPS = 10_000.0, 64


@dataclass(frozen=True)
class Rate:
    """A control rate and the physics steps the simulation takes per control period."""

    hz: float = RATE_HZ     #: control rate (Hz)
    substeps: int = 1       #: physics steps per control period, the torque held across them

    def __post_init__(self):
        if not (isinstance(self.hz, (int, float)) and math.isfinite(self.hz) and 0 < self.hz <= MAX_RATE_HZ):
            raise ValueError(f"the control rate must be a number of Hz in (0, {MAX_RATE_HZ:g}], not {self.hz!r}")
        if not (isinstance(self.substeps, int) and 1 <= self.substeps <= MAX_SUBSTEPS):
            raise ValueError(f"physics sub-steps must be a whole number in [1, {MAX_SUBSTEPS}], not {self.substeps!r}")

    @property
    def dt(self) -> float:
        """The control period (s)."""
        return 1.0 / self.hz

    @property
    def physics_dt(self) -> float:
        """The physics step (s): the period over the sub-steps."""
        return 1.0 / (self.hz * self.substeps)

    def periods(self, paper_steps: int) -> int:
        """The control periods at this rate that last as long as `paper_steps` periods of the
        paper's 240 Hz: the stages' lengths are written at 240 Hz.

        Examples
        --------
        >>> Rate(1000.0).periods(480), PAPER.periods(480)
        (2000, 480)
        """
        return max(1, round(paper_steps * self.hz / RATE_HZ))

    def text(self) -> str:
        """'240 Hz', or '240 Hz, 5 physics steps per period' (1200 Hz physics)."""
        if self.substeps == 1:
            return f"{self.hz:g} Hz"
        return f"{self.hz:g} Hz, {self.substeps} physics steps per period ({self.hz * self.substeps:g} Hz physics)"


#: The paper's loop: 240 Hz, one physics step per period.
PAPER = Rate()
