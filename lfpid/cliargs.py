"""The `lfpid` command line's arguments: one subparser per command, every argument with its help,
and the records some of them make together (a `Rate`, the acceptance `Criteria`, the deployed
loop's `Setting` fields). A parse error is one line on stderr and exit code 2, as every other
refusal (`lfpid.cli`)."""
from __future__ import annotations

import argparse
import math
import sys

from . import __version__, validate
from .acceptance import Criteria
from .errors import LfpidError
from .rate import RATE_HZ
from .references import TASKS
from .settings import EVALUATION_STEPS, RELEASED_STEPS, SETTINGS
from .zoo import EXTRA_KINDS, KINDS

#: The controllers `lfpid evaluate --controller` runs.
CONTROLLERS = ("pid", "zn", "fuzzy", "lfpid")
#: `gains.ROS_DISTROS`, named here so that parsing the command line does not import numba
ROS_DISTROS = ("humble", "jazzy", "kilted", "rolling")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one clear line instead of usage + message
        print(f"lfpid: error: {message}", file=sys.stderr)
        sys.exit(2)


def parser() -> argparse.ArgumentParser:
    """The parser of every command, its arguments each with their help."""
    p = _Parser(prog="lfpid", description="LF-PID gains and evaluation for any robot URDF.")
    p.add_argument("--version", action="version", version=f"lfpid {__version__}")
    json_help = "print JSON instead of text"
    robot_help = "franka | kuka | laikago | path to a URDF"
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    urdf = argparse.ArgumentParser(add_help=False)      # what every command that reads a robot takes
    urdf.add_argument("--package-path", action="append", default=[], metavar="DIR",
                      help="a folder holding ROS packages, where package://PKG/... meshes are looked up as DIR/PKG/... "
                           "(repeatable; ROS_PACKAGE_PATH too). A mesh found nowhere is skipped: the inertials suffice")
    clock = argparse.ArgumentParser(add_help=False)     # what every command that closes a loop on a robot takes
    clock.add_argument("--rate", type=float, default=None, metavar="HZ",
                       help=f"the control loop's rate (default {RATE_HZ:g} Hz, the paper's; evaluate: the params "
                            "file's)")
    clock.add_argument("--substeps", type=int, default=None, metavar="K",
                       help="physics steps per control period, the torque held across them (default 1, as the paper "
                            "steps PyBullet; more where lfpid info finds the URDF's damping unstable at the rate)")
    test = argparse.ArgumentParser(add_help=False)      # the acceptance test's criteria
    test.add_argument("--delay", type=int, default=Criteria.delay,
                      help=f"acceptance test: samples of actuation delay in the linearised loop (default {Criteria.delay})")
    test.add_argument("--phase-margin", type=float, default=Criteria.phase_margin_deg, metavar="DEG",
                      help="acceptance test: the least multiloop disk phase margin (default "
                           f"{Criteria.phase_margin_deg:g} deg)")
    test.add_argument("--overshoot", type=float, default=Criteria.overshoot_pct, metavar="PCT",
                      help=f"acceptance test: the most step overshoot (default {Criteria.overshoot_pct:g} %%)")
    deploy = argparse.ArgumentParser(add_help=False)    # the loop as deployed: its latency, its encoders
    deploy.add_argument("--latency", type=int, default=None, metavar="N",
                        help="periods between a torque's computation and its application in the runs (default 0, as "
                             "the paper simulates; tune --accept: the acceptance test's --delay)")
    deploy.add_argument("--encoder-counts", type=int, default=0, metavar="N",
                        help="counts per revolution the controller reads each revolute joint at, its speed the "
                             "difference of two readings (default 0: exact readings, as the paper simulates)")
    i = sub.add_parser("info", help="joints, limits, efforts and the 10-D physical features of a robot",
                       parents=[urdf, clock])
    i.add_argument("robot", help=robot_help)
    i.add_argument("--json", action="store_true", help=json_help)
    e = sub.add_parser("evaluate", help="track random sinusoids (Sec 3.4) and report MAE/RMSE/Max/Std, "
                                        "or run the released code's PD experiment (--setting released)",
                       parents=[urdf, clock, test, deploy])
    e.add_argument("robot", help=robot_help)
    e.add_argument("--setting", choices=tuple(SETTINGS), default="book",
                   help="book (default): the book's loop; released: the regime of the authors' released code, "
                        "a PD with --gains, reported by its metric and the book's")
    e.add_argument("--gains", nargs=2, type=float, metavar=("KP", "KD"),
                   help="--setting released: PyBullet's positionGain and velocityGain, shared by every joint")
    e.add_argument("--controller", choices=CONTROLLERS, default=None,
                   help="book setting; default: lfpid when --params is given, else pid")
    e.add_argument("--params", help="params file written by a later stage (or lfpid tune)")
    e.add_argument("--steps", type=int, default=None,
                   help=f"control periods (default {EVALUATION_STEPS} at 240 Hz = 10 s, as long at --rate; "
                        f"released: {RELEASED_STEPS})")
    e.add_argument("--seed", type=int, default=None, help="seed of the reference trajectory (book setting; default 0)")
    e.add_argument("--actuation", choices=("torque", "position"), default=None, help="book setting; default torque")
    e.add_argument("--task", choices=TASKS, default=None,
                   help="paper: the references of Sec 3.4; feasible: scaled to what the robot's effort and velocity "
                        "limits allow (default: the params file's task, else paper)")
    e.add_argument("--step", action="store_true",
                   help="instead, step each joint in turn from the nominal pose: rise time, overshoot, settling time")
    e.add_argument("--plot", metavar="FILE.png",
                   help="draw the run per joint (q against q_ref, the error, the torque against its limit), or the steps")
    e.add_argument("--json", action="store_true", help=json_help)
    s = sub.add_parser("synthesize", help="write perturbed variants of a robot (Algorithm 1) with validity checks",
                       parents=[urdf])
    s.add_argument("robot", help=robot_help)
    s.add_argument("--count", type=int, required=True, help="variants to draw (the base robot is added)")
    s.add_argument("--seed", type=int, default=0, help="variant m is drawn from the stream (seed, m)")
    s.add_argument("--out", required=True, help="folder for the variant URDFs and variants.json")
    s.add_argument("--json", action="store_true", help=json_help)
    z = sub.add_parser("zoo", help="write procedurally generated robots (serial arms, legged bodies) as checked URDFs")
    z.add_argument("--count", type=int, required=True, help="robots to draw")
    z.add_argument("--seed", type=int, default=0, help="zoo seed: robot k comes from the stream (seed, k)")
    z.add_argument("--out", required=True, help="folder for the URDFs and zoo.json")
    z.add_argument("--kinds", nargs="+", choices=KINDS + EXTRA_KINDS, default=None,
                   help="robot k is of kind KINDS[k mod len(KINDS)] (default: arms and legged bodies at random)")
    z.add_argument("--json", action="store_true", help=json_help)
    lb = sub.add_parser("label", help="label every variant of a folder by DE + Nelder-Mead (Algorithm 2)")
    lb.add_argument("dir", help="a folder written by lfpid synthesize")
    lb.add_argument("--budget", choices=("smoke", "default", "paper"), default="default",
                    help="the labelling budget of that profile (params/<budget>.yaml)")
    lb.add_argument("--seed", type=int, default=0, help="seed of each variant's labelling reference and search")
    lb.add_argument("--workers", type=int, default=1, help="local worker processes (joblib)")
    lb.add_argument("--scheduler", help="address of a Dask scheduler to label on instead")
    lb.add_argument("--json", action="store_true", help=json_help)
    mt = sub.add_parser("meta-train", help="train the meta-network on labelled datasets (App A.1)")
    mt.add_argument("datasets", nargs="+", help="folders written by lfpid label")
    mt.add_argument("--out", required=True, help="model file to write")
    mt.add_argument("--seed", type=int, default=0, help="seed of the weights and the train/validation split")
    mt.add_argument("--head", choices=("joint", "dof"), default="joint",
                    help="joint: works for any DOF count (default); dof: the paper's per-DOF heads")
    mt.add_argument("--epochs", type=int, default=500, help="at most this many epochs (early stopping, App A.1)")
    mt.add_argument("--json", action="store_true", help=json_help)
    tu = sub.add_parser("tune", help="LF-PID parameters for a robot from a trained model: zero-shot, or searched "
                                     "from there within --budget seconds", parents=[urdf, clock, test, deploy])
    tu.add_argument("robot", help=robot_help)
    tu.add_argument("--model", default=None,
                    help="a model file (.npz from make model, or .pt from lfpid meta-train); default: the model "
                         "shipped with lfpid (lfpid info --model says which)")
    tu.add_argument("--out", required=True, help="params file to write (lfpid evaluate --params accepts it)")
    tu.add_argument("--adapt-steps", type=int, default=0, metavar="N",
                    help="then adapt the scales by PPO (paper configuration) for N environment steps, "
                         "rounded up to whole updates of 8 x --n-steps")
    tu.add_argument("--n-steps", type=int, default=2048, help="PPO steps per environment per update (paper: 2048)")
    tu.add_argument("--seed", type=int, default=0, help="seed of the search and of PPO")
    tu.add_argument("--joints", default=None, metavar="REGEX",
                    help="tune only the joints whose names match (searched); the others are held still by the default "
                         "PID, named, and left out of the exports")
    tu.add_argument("--exclude", default=None, metavar="REGEX",
                    help="hold the joints whose names match by the default PID (default: none but a gripper's joints "
                         "whose limits cannot carry the task, which a line names)")
    tu.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                    help="the command's wall time, from its start: the robot's loading and the task's scaling, then "
                         "a search from the prediction (DE + Nelder-Mead, with the default PID and Z-N among the "
                         "candidates) with what is left; default: zero-shot")
    tu.add_argument("--evaluations", type=int, default=None, metavar="N",
                    help="search for exactly N evaluations instead of --budget (the same result for the same --seed)")
    tu.add_argument("--accept", action="store_true",
                    help="then commission the checked controller into the acceptance test (--delay, --phase-margin, "
                         "--overshoot): its base gains re-designed joint by joint on the linearised loop, the whole "
                         "test passed, or refused with the criterion that fails (tens of seconds: with --evaluations, "
                         "not --budget)")
    tu.add_argument("--task", choices=TASKS, default="feasible",
                    help="feasible (default): the references of Sec 3.4 scaled to what the robot's effort and velocity "
                         "limits allow (task_scale says how far); paper: as printed, refused when the limits cannot "
                         "do them")
    tu.add_argument("--json", action="store_true", help=json_help)
    x = sub.add_parser("export", help="a params file's physical gains for a robot stack: ros2_control YAML, csv or json")
    x.add_argument("params", help="params file written by lfpid tune (or a later stage)")
    x.add_argument("--format", choices=("ros2_control", "csv", "json"), default="ros2_control",
                   help="ros2_control (default): ros2_controllers' pid_controller layout; csv: a row per joint; json")
    x.add_argument("--ros-distro", choices=ROS_DISTROS, default="jazzy",
                   help="the ROS 2 distribution whose pid_controller keys --format ros2_control writes (humble has no "
                        "output clamp nor anti-windup strategy); default jazzy, a long-term support release, whose keys "
                        "kilted and rolling read too")
    x.add_argument("--robot", help="the robot's URDF, needed only for a params file that records no gains")
    x.add_argument("--out", help="file to write (default: stdout)")
    b = sub.add_parser("bench", help="closed-loop throughput of PID vs LF-PID, controller latency")
    b.add_argument("--robot", default="franka", help="the robot timed (default franka)")
    b.add_argument("--steps", type=int, default=1200, help="control periods per timed run")
    b.add_argument("--rounds", type=int, default=21, help="PID/LF-PID pairs")
    b.add_argument("--labelling", action="store_true",
                   help="also label 4 KUKA variants with 1 and with 2 workers (throughput and speedup), and "
                        "time a labelling evaluation against the PID loop: labelling_ratio")
    b.add_argument("--ppo", action="store_true",
                   help="also run PPO with the paper's configuration on Franka for 2 updates: ppo_fps")
    b.add_argument("--sweep", action="store_true",
                   help="also time robustness-sweep cells against the PID loop and the bare step: sweep_ratio")
    b.add_argument("--meta", nargs="+", metavar="DATASET_DIR",
                   help="also train the meta-network on these labelled datasets: training time, latency")
    b.add_argument("--variants", nargs="+", metavar="VARIANTS_DIR",
                   help="where the --meta datasets' variants.json lie, one per dataset (default: the same)")
    b.add_argument("--json", action="store_true", help=json_help)
    return p


def rate_of(args, recorded=None):
    """The loop's `Rate` from --rate and --substeps, each defaulting to `recorded`'s (a params
    file's) or the paper's."""
    from .rate import PAPER, Rate
    base = recorded or PAPER
    try:
        return Rate(base.hz if args.rate is None else args.rate, base.substeps if args.substeps is None else args.substeps)
    except ValueError as exc:
        raise LfpidError(f"--rate / --substeps: {exc}") from None


def deployed(args) -> dict:
    """--latency and --encoder-counts as `Setting` fields, each refused in one line when out of range."""
    from .settings import MAX_ENCODER_COUNTS, MAX_LATENCY
    latency = args.latency or 0
    if not 0 <= latency <= MAX_LATENCY:
        raise LfpidError(f"--latency must be a whole number of periods in [0, {MAX_LATENCY}], not {latency}")
    if not 0 <= args.encoder_counts <= MAX_ENCODER_COUNTS:
        raise LfpidError(f"--encoder-counts must be in [0, {MAX_ENCODER_COUNTS}], not {args.encoder_counts}")
    return {"latency": latency, "encoder_counts": args.encoder_counts}


def check_setting(args):
    """The check's `Setting` of `lfpid tune`: None (the library's default, the book's) when neither
    --latency nor --encoder-counts is given."""
    from dataclasses import replace

    from .settings import BOOK
    fields = deployed(args)
    return None if args.latency is None and not args.encoder_counts else replace(BOOK, **fields)


def criteria_of(args):
    """The acceptance test's criteria from the options (`acceptance.Criteria`)."""
    validate.at_least(args.delay, "--delay", 0)
    for flag, value in (("--phase-margin", args.phase_margin), ("--overshoot", args.overshoot)):
        if not (math.isfinite(value) and value >= 0):
            raise LfpidError(f"{flag} must be a number of at least 0, not {value}")
    return Criteria(delay=args.delay, phase_margin_deg=args.phase_margin, overshoot_pct=args.overshoot)
