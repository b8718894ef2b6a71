"""Disturbance scenarios of Sec 4.4.2, each drawn afresh per episode from the episode's random stream.

A `Scenario` draws a `Disturbance` (the hook of `lfpid.simulation.rollout`) from a Generator:

- none;
- random force: every `FORCE_EVERY` = 50 control periods a push of 50-150 N, in a direction
  uniform on the sphere, at the centre of mass of the end-effector link (Franka's hand, KUKA's
  flange; on Laikago, whose base is fixed, the deepest link, a toe), lasting one control period;
- payload: 0.5-2.0 kg added as a point mass at the centre of mass of the hand/flange link; on a
  robot without one (the quadruped) on the trunk, the base link. With Laikago's base fixed, a
  trunk payload loads no joint, and PyBullet frees a fixed base that is given mass, so the payload
  is then recorded but not applied: the scenario measures nothing there, and the book says so;
- parameter uncertainty: every link's mass and inertia scaled by its own factor in [0.8, 1.2] and
  every joint's friction by one in [0.5, 1.5], in the simulated body only. The controller keeps the
  nominal model (its gain units come from the `Robot`, never from the body);
- mixed: payload and parameter uncertainty together.

A disturbance changes the simulated body in `setup` and puts it back in `restore`, which the caller
runs after the episode (`episode_disturbance`), so nothing accumulates across episodes on a body
that is kept loaded.
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from . import bullet
from .bullet import pb
from .errors import LfpidError
from .robots import Robot

SCENARIOS = ("none", "random_force", "payload", "param_uncertainty", "mixed")
FORCE_RANGE, FORCE_EVERY = (50.0, 150.0), 50
PAYLOAD_RANGE = (0.5, 2.0)
MASS_INERTIA_SPREAD, FRICTION_SPREAD = 0.2, 0.5
_EE_NAMES = ("hand", "flange", "ee", "end_effector", "tool")


def payload_link(cid: int, body: int, robot: Robot) -> int:
    """The hand/flange link if the robot has one by name, else the base (-1, the trunk)."""
    for i in range(pb.getNumJoints(body, physicsClientId=cid)):
        name = pb.getJointInfo(body, i, physicsClientId=cid)[12].decode().lower()
        if any(k in name for k in _EE_NAMES) and "finger" not in name:
            return i
    return -1


@dataclass
class Disturbance:
    """One episode's disturbance: a payload (kg), parameter-uncertainty factors drawn at setup from
    `uncertainty_seed` (one per link, base first, and one friction factor per joint), and pushes
    `forces[k]` (N, world frame) on `force_link` every `FORCE_EVERY` steps. Links are PyBullet link
    indices (-1: the base). `setup` changes the body, `restore` puts it back."""

    scenario: str
    payload: float = 0.0
    uncertainty_seed: int | None = None
    force_link: int = -1
    forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    payload_at: int | None = None                          #: link the payload went on (set up)
    mass_scale: np.ndarray | None = None                   #: (links + 1,) as set up
    inertia_scale: np.ndarray | None = None
    friction_scale: np.ndarray | None = None               #: (n,)
    _saved: dict = field(default_factory=dict, repr=False)
    _joints: list[int] = field(default_factory=list, repr=False)
    _friction: list[float] = field(default_factory=list, repr=False)

    def setup(self, cid: int, body: int, robot: Robot) -> None:
        self.restore(cid, body)
        links = list(range(-1, pb.getNumJoints(body, physicsClientId=cid)))
        self._saved = {k: pb.getDynamicsInfo(body, k, physicsClientId=cid) for k in links}
        mass = {k: v[0] for k, v in self._saved.items()}
        inertia = {k: np.asarray(v[2], float) for k, v in self._saved.items()}
        if self.uncertainty_seed is not None:
            rng = np.random.default_rng(self.uncertainty_seed)
            s = MASS_INERTIA_SPREAD
            self.mass_scale = rng.uniform(1 - s, 1 + s, len(links))
            self.inertia_scale = rng.uniform(1 - s, 1 + s, len(links))
            self.friction_scale = rng.uniform(1 - FRICTION_SPREAD, 1 + FRICTION_SPREAD, robot.n_dof)
            for j, k in enumerate(links):
                mass[k] *= self.mass_scale[j]
                inertia[k] = inertia[k] * self.inertia_scale[j]
        if self.payload:
            self.payload_at = payload_link(cid, body, robot)
            mass[self.payload_at] += self.payload
        changed = [k for k in links if mass[k] != self._saved[k][0] or not np.array_equal(inertia[k], self._saved[k][2])]
        # A fixed base has mass 0 in PyBullet, and giving it any mass frees it (measured: Laikago's
        # trunk then moves and stays moved). A payload on a fixed trunk loads no joint: leave it out.
        self._saved = {k: self._saved[k] for k in changed if self._saved[k][0] > 0}
        for k in self._saved:
            pb.changeDynamics(body, k, mass=float(mass[k]), localInertiaDiagonal=inertia[k].tolist(),
                              physicsClientId=cid)
        if self.friction_scale is not None:
            self._joints, self._friction = robot.joint_indices, robot.friction.tolist()
            bullet.release_motors(cid, body, self._joints, friction=(robot.friction * self.friction_scale).tolist())

    def apply(self, cid: int, body: int, step: int) -> None:
        if len(self.forces) and step % FORCE_EVERY == 0:
            f = self.forces[(step // FORCE_EVERY) % len(self.forces)]
            pos = pb.getLinkState(body, self.force_link, physicsClientId=cid)[0]
            pb.applyExternalForce(body, self.force_link, f.tolist(), pos, pb.WORLD_FRAME, physicsClientId=cid)

    def restore(self, cid: int, body: int) -> None:
        """Put the body's masses, inertias and friction back as they were before `setup`."""
        for k, info in self._saved.items():
            pb.changeDynamics(body, k, mass=info[0], localInertiaDiagonal=list(info[2]), physicsClientId=cid)
        if self._joints:
            bullet.release_motors(cid, body, self._joints, friction=self._friction)
        self._saved, self._joints, self._friction = {}, [], []


@dataclass(frozen=True)
class Scenario:
    """A named scenario of `SCENARIOS`; `draw` makes one episode's disturbance from `rng`."""

    name: str

    def __post_init__(self):
        if self.name not in SCENARIOS:
            raise LfpidError(f"unknown scenario {self.name!r}: expected one of {', '.join(SCENARIOS)}")

    def draw(self, robot: Robot, rng: np.random.Generator, steps: int = 10_000) -> Disturbance | None:
        """The disturbance of one episode of `steps` control periods (None for "none")."""
        if self.name == "none":
            return None
        d = Disturbance(self.name)
        if self.name == "random_force":
            k = max(1, -(-steps // FORCE_EVERY))
            v = rng.normal(size=(k, 3))
            d.forces = v / np.linalg.norm(v, axis=1, keepdims=True) * rng.uniform(*FORCE_RANGE, size=(k, 1))
            d.force_link = robot.ee_link
        if self.name in ("payload", "mixed"):
            d.payload = float(rng.uniform(*PAYLOAD_RANGE))
        if self.name in ("param_uncertainty", "mixed"):
            d.uncertainty_seed = int(rng.integers(2 ** 63))
        return d


@contextlib.contextmanager
def episode_disturbance(scenario: Scenario, robot: Robot, rng: np.random.Generator, steps: int,
                        cid: int, body: int) -> Iterator[Disturbance | None]:
    """Draw one episode's disturbance; the body is restored when the block ends."""
    d = scenario.draw(robot, rng, steps)
    try:
        yield d
    finally:
        if d is not None:
            d.restore(cid, body)


# ---- the multi-seed sweep (Sec 4.4.2) ---------------------------------------------------------
@dataclass(frozen=True)
class ControllerSpec:
    """A controller of the sweep: an LF-PID theta (plain PID gains enter as the exact reduction,
    zero consequents), adapted online by the SB3 policy at `policy` (a .zip) if given."""

    name: str
    theta: np.ndarray                     #: packed theta (330n,)
    policy: str | None = None


def pid_theta(robot: Robot, gains: np.ndarray):
    """The LF-PID theta that *is* the PID with physical `gains` (3, n): unit scales, zero consequents."""
    from .controller import Theta, gain_units, inv_softplus
    th = Theta.default(robot.n_dof)
    th.kbar = inv_softplus(np.asarray(gains, float) / gain_units(robot))
    return th


def episode_seed(seed: int, episode: int) -> int:
    """The seed of episode `episode` of evaluation seed `seed`. It draws the episode's reference,
    then its disturbance: the same reference in every scenario and for every controller, so that
    both comparisons are paired."""
    return int(np.random.SeedSequence([30_000, seed, episode]).generate_state(1)[0])


def sweep_cell(robot: str, controllers: list[ControllerSpec], scenario: str, seed: int, episodes: int,
               steps: int) -> dict:
    """Every controller on the `episodes` episodes of (`scenario`, `seed`): per episode the Sec 3.4
    metrics and the per-joint MAE, and the cell's own wall `seconds` on its core (so that a resumed
    sweep still knows its throughput). Returns a JSON-ready record."""
    import time

    from stable_baselines3 import PPO
    t0 = time.perf_counter()

    from .adaptation import AdaptEnv, run_episode
    from .controller import Theta
    from .robots import load_robot
    r = load_robot(robot)
    out = {"robot": r.name, "urdf": r.urdf, "scenario": scenario, "seed": seed, "episodes": {}}
    seeds = [episode_seed(seed, e) for e in range(episodes)]
    # one environment (one URDF load) for every controller: each episode starts from theta0
    env = AdaptEnv(r, params=Theta.unpack(controllers[0].theta, r.n_dof), episode_steps=steps,
                   scenario=Scenario(scenario))
    try:
        for spec in controllers:
            env.theta0 = Theta.unpack(spec.theta, r.n_dof)
            policy = PPO.load(spec.policy, device="cpu") if spec.policy else None
            out["episodes"][spec.name] = [{"seed": e.seed, **{k: getattr(e.metrics, k) for k in
                                           ("mae_deg", "rmse_deg", "max_deg", "std_deg", "stable")},
                                           "per_joint_mae": [pj["mae"] for pj in e.metrics.per_joint]}
                                          for e in (run_episode(env, s, policy) for s in seeds)]
    finally:
        env.close()
    out["seconds"] = time.perf_counter() - t0
    return out


def sweep(cells: list[dict], controllers: dict[str, list[ControllerSpec]], out, episodes: int, steps: int,
          workers: int = 1, scheduler: str | None = None, progress: bool = True) -> list[dict]:
    """Run `sweep_cell` for every cell {robot, scenario, seed} (controllers by robot) through the
    parallel layer. Each finished cell is written atomically to out/cells/; a cell whose file holds
    the same key (controllers, sizes, code) is not redone. Returns every cell's record."""
    import hashlib
    from pathlib import Path

    from .artifacts import read_json, write_json
    from .parallel import run_parallel
    out = Path(out)
    here = Path(__file__).resolve().parent
    code = hashlib.sha256(b"".join((here / f"{m}.py").read_bytes() for m in
                                   ("scenarios", "adaptation", "controller", "simulation", "metrics", "robots")))

    def key(c):
        h = code.copy()
        h.update(repr((c["robot"], c["scenario"], c["seed"], episodes, steps)).encode())
        for spec in controllers[c["robot"]]:
            h.update(spec.name.encode() + np.ascontiguousarray(spec.theta).tobytes())
            if spec.policy:
                h.update(Path(spec.policy).read_bytes())
        return h.hexdigest()

    def path(c):
        return out / "cells" / f"{Path(c['robot']).stem}-{c['scenario']}-{c['seed']}.json"

    keys = [key(c) for c in cells]
    done = {}
    for i, c in enumerate(cells):
        try:
            rec = read_json(path(c))
        except (FileNotFoundError, ValueError):
            continue
        if rec.get("key") == keys[i]:
            done[i] = rec
    todo = [i for i in range(len(cells)) if i not in done]
    tasks = [{"index": i, "robot": cells[i]["robot"], "controllers": controllers[cells[i]["robot"]],
              "scenario": cells[i]["scenario"], "seed": cells[i]["seed"], "episodes": episodes, "steps": steps}
             for i in todo]
    for i, rec in run_parallel(_indexed_cell, tasks, workers, scheduler, progress, desc="sweep",
                               total=len(cells), initial=len(done)):
        done[i] = {**rec, "key": keys[i]}
        write_json(path(cells[i]), done[i])
    return [done[i] for i in range(len(cells))]


def _indexed_cell(index: int, **task) -> tuple[int, dict]:
    from .artifacts import jsonable
    return index, jsonable(sweep_cell(**task))
