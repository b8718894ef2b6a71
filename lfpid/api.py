"""The Python API: tune a robot, look at its gains, export them, evaluate them.

`lfpid.tune` is `lfpid tune`: the shipped model's zero-shot prediction (or a model of your own),
through the stability check, or, with a budget, the search warm-started there. It returns a
`TunedGains`: the robot, the checked parameters, and their physical gains per joint.

Examples
--------
>>> import lfpid
>>> tuned = lfpid.tune("kuka")
>>> tuned.gains.joints[0].joint, tuned.gains.joints[0].units[0]
('lbr_iiwa_joint_1', 'N m/rad')
>>> tuned.export("csv").splitlines()[0].split(",")[:4]
['joint', 'kp', 'ki', 'kd']
>>> result = tuned.evaluate(seed=3)
>>> result.verdict.verdict, result.acceptance.accepted
('not accepted', False)
>>> result.verdict.not_accepted_because.split(":")[0]
'unstable with 1 sample of delay at the nominal pose'
>>> lfpid.evaluate("kuka", "pid", seed=3).verdict.verdict
'not accepted'

The run tracks either way; "tracks" is kept for a controller the acceptance test accepts, such as
one `tune(..., acceptance=Criteria())` commissions into it (`lfpid.commissioning`), or refuses.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

from . import seeds, shipped
from .acceptance import DEFAULT, Acceptance, Criteria, accept
from .baselines import ziegler_nichols
from .controller import Controller, Theta, manual_fuzzy_theta
from .errors import LfpidError
from .gains import DEFAULT_ROS_DISTRO, Gains, export, gains_of
from .metrics import Metrics
from .paramfile import save_params
from .predictor import Predictor
from .rate import PAPER, Rate
from .references import PAPER_TASK, Task
from .response import step_responses
from .robots import Robot, load_robot
from .selection import EVERY_JOINT, Selection, held_by_pid, select
from .settings import EVALUATION_STEPS, SETTINGS, Setting
from .simulation import rollout
from .stability import Verdict, checked_prediction, run_verdict, task_for
from .trace import Trace

#: The controllers `evaluate` builds by name (or give it a `TunedGains` or a `Theta`).
CONTROLLERS = ("pid", "zn", "fuzzy")


class Evaluation(NamedTuple):
    """One evaluation run (`evaluate`): its metrics (Sec 3.4), its verdict and what it ran."""

    robot: str
    controller: str
    seed: int
    steps: int
    task_scale: float
    metrics: Metrics
    verdict: Verdict                #: the run's, judged beside the acceptance test (`Verdict.judged`)
    trace: Trace                    #: the run itself
    acceptance: Acceptance          #: the controller's: the engineer's acceptance test (`lfpid.acceptance`)


@dataclass(frozen=True)
class TunedGains:
    """What `tune` hands out: a controller that passed the stability check on `task`.

    :param robot: the robot
    :param theta: the checked LF-PID parameters
    :param backoff: the check's bandwidth back-off (1: none)
    :param task: the task it was checked on
    :param how: "zero-shot" or "searched: <candidate>"
    :param search: what the search tried and cost (`budgeted.Tuned`), when there was one
    :param selection: the joints held by the default PID, not tuned (`selection.Selection`)
    :param acceptance: the engineer's acceptance test it passed, when it was commissioned into it
        (`tune`'s `acceptance`)
    """

    robot: Robot
    theta: Theta
    backoff: float
    task: Task
    how: str
    search: object | None = None
    selection: Selection = EVERY_JOINT
    acceptance: Acceptance | None = None

    @property
    def gains(self) -> Gains:
        """The physical gains per joint (`gains.gains_of`), the held joints named only."""
        return gains_of(self.robot, self.theta, self.backoff, self.selection.held)

    def table(self) -> str:
        """The per-joint table `lfpid tune` prints."""
        return self.gains.table()

    def export(self, fmt: str = "ros2_control", ros_distro: str = DEFAULT_ROS_DISTRO) -> str:
        """The gains as "ros2_control" YAML, "csv" or "json" text (`gains.export`).

        :param fmt: "ros2_control", "csv" or "json"
        :param ros_distro: for "ros2_control", the ROS 2 distribution whose pid_controller keys to write:
            humble, jazzy (default), kilted or rolling (`gains.ROS_DISTROS`)
        """
        return export(self.gains, fmt, ros_distro)

    def step(self) -> list:
        """Each joint's step response (`step`)."""
        return step(self.robot, self)

    def evaluate(self, seed: int = 0, steps: int | None = None) -> Evaluation:
        """Run the controller on the fresh reference of `seed` (`evaluate`)."""
        return evaluate(self.robot, self, seed=seed, steps=steps, task=self.task)

    def save(self, path: str | os.PathLike, source: str = "lfpid.tune") -> None:
        """Write the params file `lfpid evaluate --params` and `lfpid export` read."""
        extra = {} if self.acceptance is None else {"acceptance": self.acceptance.as_dict(
            [j.name for j in self.robot.joints])}
        save_params(path, self.robot, self.theta, source=f"{source} ({self.how})", backoff=self.backoff,
                    held=self.selection.held, task_scale=self.task.scale, **extra)


def tune(robot: str | Robot, model=None, rate: Rate = PAPER, budget: float | None = None, evaluations: int | None = None,
         seed: int = 0, task: str = "feasible", progress: bool = False, joints: str | None = None,
         exclude: str | None = None, started: float | None = None,
         acceptance: Criteria | None = None, setting: Setting | None = None) -> TunedGains:
    """Tune `robot` (a name, a URDF path or a `Robot`) as `lfpid tune` does.

    :param robot: franka | kuka | laikago, a URDF path, or a loaded `Robot`
    :param model: a `predictor.Predictor` or `meta.MetaModel`, a model file, or None for the shipped model
    :param rate: the loop's rate and physics sub-steps, for a robot given by name or path
    :param budget: seconds of wall time for the whole call, from `started`, spent on a search from the
        prediction once the robot is loaded and its task scaled; None (default) for zero-shot
    :param evaluations: an exact count of search evaluations instead of `budget`
    :param seed: the search's seed
    :param task: "feasible" (default) to scale the paper's references to what the limits allow
        (`TunedGains.task.scale` says how far), or "paper" for them as printed
    :param progress: a line per search stage on stderr
    :param joints: a regular expression: tune only the joints whose names it matches (`selection.select`)
    :param exclude: a regular expression: hold the joints whose names it matches by the default PID
    :param started: the `time.perf_counter()` the budget runs from (`lfpid tune`: the command's
        start); the call's own start when None
    :param acceptance: the acceptance test's criteria to commission the checked controller into
        (`commissioning.commission`, then the check again with no back-off); None: checked only
    :param setting: the loop's regime in the check's runs (`settings.Setting`: its latency, its
        encoders); None: the book's. After commissioning the check runs with at least the
        acceptance test's delay as its latency
    :return: the checked controller (`TunedGains`)
    :raises LfpidError: an unreadable model, a task the robot cannot do (`feasibility.Infeasible`),
        no controller that passes the check (`stability.Refused`), or, with `acceptance`, none that
        passes the acceptance test (`commissioning.NotAccepted`)
    """
    started = time.perf_counter() if started is None else started
    if acceptance is not None and budget is not None:
        raise LfpidError("commissioning into the acceptance test takes its own tens of seconds, beyond any budget "
                         "of wall time: search by a count of evaluations instead, or not at all")
    check = SETTINGS["book"] if setting is None else setting
    model = _model(model)
    robot = robot if isinstance(robot, Robot) else load_robot(robot, rate)
    chosen = select(robot, joints, exclude)
    checked_task = task_for(robot, task, chosen.held)
    prediction = held_by_pid(model.predict(robot), chosen.held)
    if budget is None and evaluations is None:
        theta, backoff = checked_prediction(robot, prediction, task=checked_task, setting=check)
        tuned = TunedGains(robot, theta, backoff, checked_task, "zero-shot", selection=chosen)
    else:
        from .budgeted import budgeted_search  # scipy.optimize: only a budgeted search needs it
        found = budgeted_search(robot, prediction, seconds=budget, evaluations=evaluations, seed=seed,
                                task=checked_task, progress=progress, started=started, setting=check)
        tuned = TunedGains(robot, found.theta, found.backoff, checked_task, f"searched: {found.name}", found, chosen)
    if acceptance is None:
        return tuned
    return _commissioned(tuned, acceptance, seed, replace(check, latency=max(check.latency, acceptance.delay)))


def _commissioned(tuned: TunedGains, criteria: Criteria, seed: int, setting: Setting) -> TunedGains:
    """`tuned` commissioned into the acceptance test (`commissioning.commission`, the held joints'
    PID kept), then checked again on its task in `setting` with no back-off: a slower loop would
    leave the set."""
    from .commissioning import commission  # scipy.optimize: only commissioning needs it
    robot = tuned.robot
    done = commission(robot, tuned.theta, criteria, seed=seed, fixed=tuned.selection.held,
                      frequency_hz=tuned.task.frequency[1])
    theta, backoff = checked_prediction(robot, done.theta, task=tuned.task, backoffs=0, setting=setting)
    return replace(tuned, theta=theta, backoff=backoff * tuned.backoff, how=f"{tuned.how}, commissioned",
                   acceptance=done.acceptance)


def _model(model):
    """A predictor from what `tune` was given."""
    if model is None or isinstance(model, (str, os.PathLike)):
        return load_model(None if model is None else str(model))
    return model


def load_model(path: str | None):
    """The predictor of a model file: a `predictor.Predictor` npz, or a torch `meta.MetaModel` (.pt)
    turned into one (which imports torch); the shipped one (`lfpid.shipped`) when `path` is None."""
    if path is None:
        return shipped.load()
    if Path(path).suffix == ".npz":
        return Predictor.load(path)
    from .meta import MetaModel  # torch: only a .pt model needs it
    return MetaModel.load(path).predictor()


def evaluate(robot: str | Robot, controller="pid", seed: int = 0, steps: int | None = None,
             task: Task = PAPER_TASK, actuation: str = "torque", criteria: Criteria = DEFAULT,
             latency: int = 0, encoder_counts: int = 0) -> Evaluation:
    """Run a controller on `robot` along the evaluation reference of `seed` (`seeds.evaluation`),
    as `lfpid evaluate` does, and judge the run (`stability.run_verdict`) and the controller
    (`acceptance.accept`, beside it: a run can track with a controller no engineer would deploy).

    :param robot: a name, a URDF path or a `Robot`
    :param controller: "pid", "zn" or "fuzzy" (`CONTROLLERS`), a `TunedGains`, or a `Theta`
    :param seed: the reference's seed
    :param steps: control periods (None: `EVALUATION_STEPS` at 240 Hz, as long at the robot's rate)
    :param task: the task the reference is drawn from
    :param actuation: "torque" (the book's) or "position"
    :param criteria: the acceptance test's thresholds and delay
    :param latency: periods between a torque's computation and its application in the run
    :param encoder_counts: counts per revolution the run's controller reads its joints at (0: exact)
    """
    robot = robot if isinstance(robot, Robot) else load_robot(robot)
    ctl, name = controller_for(robot, controller, seed)
    ref = task.reference(robot, seeds.evaluation(seed))
    steps = robot.rate.periods(EVALUATION_STEPS) if steps is None else steps
    trace = rollout(robot, ctl, ref, steps, setting=replace(SETTINGS["book"], actuation=actuation, latency=latency,
                                                            encoder_counts=encoder_counts))
    test = accept(robot, ctl, criteria)
    return Evaluation(robot.name, name, seed, steps, task.scale, trace.metrics(),
                      run_verdict(robot, trace, ref).judged(test), trace, test)


def controller_for(robot: Robot, controller, seed: int = 0):
    """(the `controller.Controller`, its name) for "pid", "zn" (its experiment seeded by `seed`),
    "fuzzy", a `TunedGains` or a `Theta`."""
    if isinstance(controller, TunedGains):
        return Controller.lfpid(robot, controller.theta), "lfpid"
    if isinstance(controller, Theta):
        return Controller.lfpid(robot, controller), "lfpid"
    if controller == "pid":
        return Controller.pid(robot), "pid"
    if controller == "zn":
        return ziegler_nichols(robot, seed=seed).controller(robot), "zn"
    if controller == "fuzzy":
        return Controller.lfpid(robot, manual_fuzzy_theta(robot.n_dof)), "fuzzy"
    raise LfpidError(f"unknown controller {controller!r}: one of {', '.join(CONTROLLERS)}, a TunedGains or a Theta")


def step(robot: str | Robot, controller="pid", seed: int = 0) -> list:
    """Each joint's step response (`response.step_responses`): [(StepInfo, Trace)] per joint."""
    robot = robot if isinstance(robot, Robot) else load_robot(robot)
    return step_responses(robot, controller_for(robot, controller, seed)[0])

