"""The `lfpid` command: info, evaluate, synthesize, zoo, label, meta-train, tune, bench.

Bad input: one line on stderr, exit code 2."""
# Each command imports its stage inside its own function: a command loads only what it needs
# (`lfpid info` loads no torch, stable_baselines3 or papermill), so its start-up does not pay for the others'.
from __future__ import annotations

import io
import json
import math
import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from . import cliargs, validate
from .artifacts import jsonable, write_bytes, write_text
from .errors import LfpidError, UnitError
from .references import PAPER_TASK, Task
from .settings import EVALUATION_STEPS, RELEASED_STEPS, SETTINGS
from .zoo import generate


def _print(obj: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(jsonable(obj), indent=1))
        return
    for k, v in obj.items():
        if v is None or isinstance(v, (list, dict)):      # --json carries them; the tables follow
            continue
        print(f"{k:>24}: {v:.4g}" if isinstance(v, float) else f"{k:>24}: {v}")
    if "gains" in obj:
        from .gains import Gains
        print(Gains.from_dict(obj["gains"]).table())
    elif isinstance(obj.get("joints"), list):
        print(_joints_table(obj["joints"]))
        if obj.get("plant"):
            from .linearised import PlantDamping
            print(PlantDamping.from_dict(obj["plant"]).text())
        if locked := [j["name"] for j in obj["joints"] if j.get("locked")]:
            print(f"locked by their limits (lower = upper; PyBullet holds them there): {', '.join(locked)}")
    if "acceptance" in obj:
        from .acceptance import report_text
        print(report_text(obj["acceptance"]))
    if "step_info" in obj:
        print(_table([("joint", "step", "rise (s)", "settling (s)", "overshoot %", "steady-state error %")]
                     + [(i["joint"], f"{i['step']:.4g}", "-" if i["rise_time"] is None else f"{i['rise_time']:.3f}",
                         f"{i['settling_time']:.3f}", f"{i['overshoot_pct']:.1f}", f"{i['steady_state_error_pct']:.2f}")
                        for i in obj["step_info"]]))


def _joints_table(joints: list[dict]) -> str:
    """`lfpid info`'s joints as text: name, type, limits, effort, velocity, damping (as simulated, and
    the URDF's where the stability cap lowered it), friction."""
    def num(x):
        return "-" if x is None else f"{x:.4g}"
    rows = [("joint", "type", "lower", "upper", "effort", "velocity", "damping", "friction")]
    rows += [(j["name"], j["type"], num(j["lower"]), num(j["upper"]),
              num(j["effort"]) + ("" if j["effort_from_urdf"] else " (fallback)"), num(j["velocity"]),
              num(j["damping"]) + ("" if j["damping"] == j.get("damping_urdf", j["damping"])
                                   else f" (URDF {num(j['damping_urdf'])})"), num(j["friction"])) for j in joints]
    return _table(rows)


def _table(rows: list[tuple[str, ...]]) -> str:
    """Rows of cells as aligned text, the first row the header."""
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def cmd_info(args) -> dict:
    from .robots import load_robot
    return load_robot(args.robot, cliargs.rate_of(args)).info()


def cmd_evaluate(args) -> dict:
    validate.at_least(args.steps, "--steps", 1)
    validate.at_least(args.seed, "--seed", 0)
    if args.params is not None:
        validate.input_file(args.params, "params file")
    if args.plot is not None:
        validate.output_file(args.plot, "--plot")
    if args.setting == "released":
        return _evaluate_released(args)
    if args.gains is not None:
        raise LfpidError("--gains applies to --setting released; the book setting takes --controller or --params")
    from .api import evaluate
    from .paramfile import load_params, params_rate, params_task
    from .robots import load_robot
    rate = cliargs.rate_of(args, params_rate(args.params) if args.params else None)
    steps, seed = args.steps or rate.periods(EVALUATION_STEPS), args.seed or 0
    kind = args.controller or ("lfpid" if args.params else "pid")
    if kind == "lfpid" and not args.params:
        raise LfpidError("--controller lfpid needs --params FILE")
    if args.params and kind != "lfpid":
        raise LfpidError(f"--params applies to the lfpid controller, not {kind}")
    robot = load_robot(args.robot, rate)
    theta = load_params(args.params, robot) if kind == "lfpid" else None
    if args.step:
        return _steps(args, robot, theta if theta is not None else kind, seed)
    task = _task(robot, args.task, params_task(args.params) if args.params else None)
    run = evaluate(robot, theta if theta is not None else kind, seed=seed, steps=steps, task=task,
                   actuation=args.actuation or "torque", criteria=cliargs.criteria_of(args), **cliargs.deployed(args))
    out = {"robot": robot.name, "controller": kind, "rate": robot.rate.text(), "steps": steps, "seed": seed,
           "task_scale": task.scale,
           **run.metrics.as_dict(), **run.verdict._asdict(),
           "acceptance": run.acceptance.as_dict([j.name for j in robot.joints])}
    for pj, j in zip(out["per_joint"], robot.joints):
        pj["joint"] = j.name
    if args.plot:
        from .responseplot import tracking
        _save_figure(tracking(run.trace, [j.name for j in robot.joints], robot.effort), args.plot)
        out["plot"] = args.plot
    if theta is not None:
        from .gains import gains_of
        from .paramfile import params_backoff
        out["gains"] = gains_of(robot, theta, params_backoff(args.params)).as_dict()
    return out


def _steps(args, robot, controller, seed: int) -> dict:
    """`lfpid evaluate --step`: each joint's step response (`response.step_responses`)."""
    from .api import step
    runs = step(robot, controller, seed)
    if args.plot:
        from .responseplot import steps
        _save_figure(steps([t for _, t in runs], [i for i, _ in runs]), args.plot)
    return {"robot": robot.name, "controller": args.controller or ("lfpid" if args.params else "pid"),
            "plot": args.plot, "step_info": [i._asdict() for i, _ in runs]}


def _save_figure(fig, path: str) -> None:
    """Write a figure atomically (the format from the file's suffix), and free it."""
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=120, format=Path(path).suffix.lstrip(".") or "png")
        write_bytes(path, buf.getvalue())
    except (OSError, ValueError) as exc:
        raise LfpidError(f"cannot write the figure {path}: {exc}") from None
    finally:
        plt.close(fig)


def _task(robot, mode: str | None, recorded: float | None):
    """The task of an evaluation: `--task` when given, else the params file's, else the paper's."""
    from .stability import task_for
    if mode is not None:
        return task_for(robot, mode) if mode == "feasible" else PAPER_TASK
    return PAPER_TASK if recorded is None else Task(recorded)


def _evaluate_released(args) -> dict:
    """`lfpid evaluate --setting released`: the released code's PD run, by its metric and the book's."""
    from .robots import load_robot
    from .simulation import released_rollout
    for flag, value in (("--controller", args.controller), ("--params", args.params), ("--seed", args.seed),
                        ("--actuation", args.actuation)):
        if value is not None:
            raise LfpidError(f"{flag} applies to the book setting; the released setting runs a PD with --gains KP KD "
                             "on its fixed reference under position control")
    if args.gains is None:
        raise LfpidError("--setting released needs --gains KP KD")
    kp, kd = args.gains
    robot = load_robot(args.robot)
    steps = args.steps or RELEASED_STEPS
    run = released_rollout(robot, kp, kd, steps)
    book = run.book.as_dict()
    per_joint = [{**r, "book_unit": b["unit"], "book_mae": b["mae"]}
                 for r, b in zip(run.released.as_dict()["per_joint"], book.pop("per_joint"))]
    return {"robot": robot.name, "setting": "released", "setting_fields": SETTINGS["released"].as_dict(),
            "controller": "pd", "kp": kp, "kd": kd, "steps": steps, "stable": run.trace.stable,
            "unstable_because": run.trace.failure.text() if run.trace.failure else None,
            "mae_deg": run.mae_deg, "overall_deg": run.overall_deg,
            "book_mae_deg": run.book.mae_deg, "book_mae_mm": run.book.mae_mm, "book": book, "per_joint": per_joint}


def cmd_synthesize(args) -> dict:
    from .synthesis import CHECKS, synthesize
    validate.output_folder(args.out)
    validate.at_least(args.count, "--count", 1)
    validate.at_least(args.seed, "--seed", 0)
    entries = synthesize(args.robot, args.count, args.seed, args.out)
    return {"out": args.out, "variants": len(entries),
            "passed_all_checks": sum(all(e["checks"][c]["passed"] for c in CHECKS) for e in entries)}


def cmd_zoo(args) -> dict:
    validate.output_folder(args.out)
    validate.at_least(args.count, "--count", 1)
    validate.at_least(args.seed, "--seed", 0)
    entries = generate(args.count, args.seed, args.out, tuple(args.kinds) if args.kinds else None)
    return {"out": args.out, "robots": len(entries), "kinds": dict(Counter(e["kind"] for e in entries)),
            "dof": [min(e["n_dof"] for e in entries), max(e["n_dof"] for e in entries)],
            "passed_all_checks": sum(all(c["passed"] for c in e["checks"].values()) for e in entries)}


def cmd_label(args) -> dict:
    from .profile import load_profile
    from .labelling import label_dataset
    validate.output_folder(validate.input_folder(args.dir, "label folder"), "label folder")  # labels are written into it
    validate.at_least(args.workers, "--workers", 1)
    validate.at_least(args.seed, "--seed", 0)
    validate.scheduler(args.scheduler)
    labels = label_dataset(args.dir, load_profile(args.budget).labelling.budget, seed=args.seed, workers=args.workers,
                           scheduler=args.scheduler, progress=not args.json)
    rmse = [v["rmse"] for v in labels.values()]
    return {"dir": args.dir, "labelled": len(labels), "rmse_mean": float(np.mean(rmse)) if rmse else None,
            "rmse_unit": next((v["rmse_unit"] for v in labels.values()), None),
            "seconds_mean": float(np.mean([v["seconds"] for v in labels.values()])) if rmse else None}


def cmd_meta_train(args) -> dict:
    from .dataset import load_dataset
    from .meta import TrainConfig, train
    validate.at_least(args.epochs, "--epochs", 1)
    validate.output_file(args.out)
    for d in args.datasets:
        validate.input_folder(d, "dataset")
    samples = load_dataset(args.datasets)
    model = train(samples, TrainConfig(head=args.head, seed=args.seed, epochs=args.epochs))
    model.save(args.out)
    h = model.history
    return {"model": args.out, "samples": len(samples), "head": args.head, "epochs": h["epochs"],
            "best_epoch": h["best_epoch"], "train_nmae": h["train_nmae"], "val_nmae": h["val_nmae"],
            "seconds": h["seconds"], "trainable_parameters": model.trainable_parameters}


def _shipped_line() -> str:
    from .shipped import provenance
    p = provenance()
    return f"{p.model}, chapter 11 at {p.profile} seed {p.seed}, commit {p.commit[:10]}, sha256 {p.sha256[:12]}"


def cmd_tune(args) -> dict:
    from .paramfile import save_params
    from .stability import checked_prediction
    if args.accept and args.adapt_steps:
        raise LfpidError("--accept commissions the zero-shot or searched controller: PPO's scales would leave it "
                         "untested, so not with --adapt-steps")
    if args.adapt_steps < 0 or args.n_steps < 1:
        raise LfpidError("--adapt-steps must be at least 0 and --n-steps at least 1")
    if args.budget is not None and args.evaluations is not None:
        raise LfpidError("give --budget SECONDS or --evaluations N, not both")
    if args.evaluations is not None and args.evaluations < 0:
        raise LfpidError("--evaluations must be at least 0")
    if args.budget is not None and not (args.budget > 0 and math.isfinite(args.budget)):
        raise LfpidError(f"--budget must be a positive number of seconds, not {args.budget}")
    from .api import load_model, tune
    from .selection import held_by_pid
    validate.output_file(args.out, inputs=(args.robot, args.model))    # before the check's seconds are spent
    if args.model is not None:
        validate.input_file(args.model, "--model")                     # a FIFO or a folder would block or fail late
    model = load_model(args.model)            # a bad model file fails before the robot is loaded
    model_name = Path(args.model).name if args.model else f"shipped ({_shipped_line()})"    # no machine path
    # never hands out a controller that diverges on the task or does not track it: checked, backed off, or refused
    tuned = tune(args.robot, model, rate=cliargs.rate_of(args), budget=args.budget, evaluations=args.evaluations,
                 seed=args.seed, task=args.task, progress=sys.stderr.isatty(), joints=args.joints, exclude=args.exclude,
                 started=args.started, acceptance=cliargs.criteria_of(args) if args.accept else None,
                 setting=cliargs.check_setting(args))
    held = tuned.selection.held
    robot, theta, backoff, task, how = tuned.robot, tuned.theta, tuned.backoff, tuned.task, tuned.how
    search = None if tuned.search is None else {
        "chosen": tuned.search.name, "score": tuned.search.score, "candidates": tuned.search.candidates,
        "evaluations": tuned.search.evaluations, "seconds": tuned.search.seconds, "seed": args.seed}
    from .gains import gains_of
    out = {"robot": robot.name, "n_dof": robot.n_dof, "rate": robot.rate.text(), "params": args.out,
           "param_dim": robot.param_dim,
           "backoff": backoff, "task_scale": task.scale, "tuned": how, "held": tuned.selection.note}
    if search is not None:
        out["search"] = search
    if tuned.acceptance is not None:
        out["acceptance"] = tuned.acceptance.as_dict([j.name for j in robot.joints])
    if args.adapt_steps == 0:
        save_params(args.out, robot, theta, source=f"lfpid tune --model {model_name} ({how})", backoff=backoff,
                    held=held, task_scale=task.scale, **({"search": search} if search else {}),
                    **({"acceptance": out["acceptance"]} if "acceptance" in out else {}))
        return {**out, "gains": tuned.gains.as_dict()}
    from .adapt_env import AdaptEnv
    from .evaluation import run_episode
    from .ppo import PPOConfig, train_ppo
    config = PPOConfig(total_steps=args.adapt_steps, n_steps=args.n_steps, seed=args.seed)
    run_dir = Path(args.out).resolve().with_suffix(".ppo")
    adapted = train_ppo(robot, theta, "scales", config, out=run_dir, progress=not args.json)
    # a params file is static: it holds the scales the policy reaches on a validation episode
    env = AdaptEnv(robot, params=theta, episode_steps=config.episode_steps)
    try:
        val_seed = config.validation_seeds[0]
        zero_shot, final = run_episode(env, val_seed), run_episode(env, val_seed, adapted.policy)
    finally:
        env.close()
    # the same check for what is written, the held joints' PID untouched by the policy
    adapted_theta, adapted_backoff = checked_prediction(robot, held_by_pid(final.theta, held), task=task)
    policy = os.path.relpath(run_dir / "best_model.zip", Path(args.out).resolve().parent)   # beside the file, portable
    save_params(args.out, robot, adapted_theta, policy=policy, task_scale=task.scale, backoff=adapted_backoff, held=held,
                source=f"lfpid tune --model {model_name} --adapt-steps {args.adapt_steps} (PPO on the scales)")
    return {**out, "gains": gains_of(robot, adapted_theta, adapted_backoff, held).as_dict(),
            "adapted_backoff": adapted_backoff, "ppo_steps": adapted.record["timesteps"],
            "policy": str(run_dir / "best_model.zip"),
            "validation_mae_deg_zero_shot": zero_shot.metrics.mae_deg, "validation_mae_deg_adapted": final.metrics.mae_deg}


def cmd_export(args) -> dict:
    from .gains import export, gains_of
    from .paramfile import load_params, params_backoff, params_gains
    validate.input_file(args.params, "params file")
    if args.out is not None:
        validate.output_file(args.out, inputs=(args.params, args.robot))
    gains = params_gains(args.params)
    if gains is None:
        if args.robot is None:
            raise LfpidError(f"params file {args.params} records no physical gains: give --robot URDF to compute them")
        from .robots import load_robot
        robot = load_robot(args.robot)
        gains = gains_of(robot, load_params(args.params, robot), params_backoff(args.params))
    text = export(gains, args.format, args.ros_distro)
    if args.out is None:
        return {"text": text}
    write_text(args.out, text)
    return {"robot": gains.robot, "format": args.format, "out": args.out, "joints": len(gains.joints),
            **({"ros_distro": args.ros_distro} if args.format == "ros2_control" else {})}


def cmd_bench(args) -> dict:
    from .bench import GOALS, bench, labelling_bench, labelling_speedup, meta_cost, ppo_fps, sweep_bench
    if args.variants and len(args.variants) != len(args.meta or ()):
        raise LfpidError("--variants needs one folder per --meta dataset")
    validate.at_least(args.steps, "--steps", 1)
    validate.at_least(args.rounds, "--rounds", 1)
    out = bench(spec=args.robot, steps=args.steps, rounds=args.rounds)
    if args.labelling:
        out.update(labelling_speedup())
        out.update(labelling_bench())
    if args.ppo:
        out.update(ppo_fps())
    if args.sweep:
        # its pid_loop_steps_per_s, measured beside the sweep cells, replaces the one beside LF-PID
        out.update(sweep_bench(spec=args.robot, steps=args.steps))
    if args.meta:
        out.update(meta_cost(args.meta, args.variants))
    out["goals"] = {k: {"goal": g, "measured": out[k], "met": out[k] >= g} for k, g in GOALS.items() if k in out}
    return out


def main(argv: list[str] | None = None) -> int:
    started = time.perf_counter()             # `lfpid tune --budget` counts from here
    args = cliargs.parser().parse_args(argv)
    args.started = started
    if getattr(args, "package_path", None):                 # lfpid.urdf reads it, and so do the workers
        os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(
            [os.path.abspath(d) for d in args.package_path] + [d for d in [os.environ.get("ROS_PACKAGE_PATH")] if d])
    try:
        out = {"info": cmd_info, "evaluate": cmd_evaluate, "synthesize": cmd_synthesize, "zoo": cmd_zoo, "label": cmd_label,
               "meta-train": cmd_meta_train, "tune": cmd_tune, "export": cmd_export, "bench": cmd_bench}[args.cmd](args)
    except LfpidError as exc:
        print(f"lfpid: error: {exc}", file=sys.stderr)
        return 2
    except UnitError as exc:
        print(f"lfpid: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("lfpid: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:                  # the machine refused: a name too long, a full disk, no permission
        print(f"lfpid: error: {_os_error(exc)}", file=sys.stderr)
        return 2
    try:
        if set(out) == {"text"}:           # an export to stdout: the file's text alone
            sys.stdout.write(out["text"])
        else:
            _print(out, getattr(args, "json", False))
        sys.stdout.flush()
    except BrokenPipeError:                 # the reader left (`| head`): nothing more to say to it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        print(f"lfpid: error: cannot write the output: {_os_error(exc)}", file=sys.stderr)
        return 2
    return 0


def _os_error(exc: OSError) -> str:
    """An OSError in one line: what the system said, and of which file (its name cut to 80 characters)."""
    name = exc.filename if isinstance(exc.filename, str) else None
    if name is not None and len(name) > 80:
        name = name[:40] + "..." + name[-37:]
    return f"{name}: {exc.strerror or exc}" if name else str(exc.strerror or exc)


if __name__ == "__main__":
    sys.exit(main())
